"""Restoring user rows: a custom barrier's inequality may ask to undo a violation."""

from __future__ import annotations

import numpy as np
import pytest

import qpik


class AbovePlane(qpik.Limit):
    """Keep a site above z = height; below it, ask it up by at most ``back`` [m] a step."""

    def __init__(self, model, site: str, height: float, back: float, declare: bool = True):
        super().__init__(model)
        self.site, self.height, self.back, self.declare = site, height, back, declare

    def inequality(self, config, dt):
        z = config.frame_pose(self.site)[2, 3]
        row = -config.frame_jacobian(self.site)[2:3]
        vector = np.array([max(z - self.height, -self.back)])
        return qpik.Inequality(row, vector, ("plane",), 0.005 if self.declare else None)


def panda_below(height_above: float) -> tuple[qpik.Configuration, float, list[qpik.Task]]:
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    z = config.frame_pose("ee")[2, 3]
    down = qpik.PoseTask("ee", orientation_cost=0.0, gain=0.1)
    target = config.frame_pose("ee")
    target[2, 3] -= 0.2
    down.set_target(target)  # a pull further down, against the barrier
    return config, z + height_above, [down, qpik.PostureTask(model, cost=1e-3)]


def test_a_restoring_barrier_brings_a_violated_state_back() -> None:
    config, height, tasks = panda_below(0.03)  # the hand starts 3 cm below the plane
    barrier = AbovePlane(config.model, "ee", height, back=0.005)
    limits = [qpik.JointPositionLimit(config.model), qpik.JointVelocityLimit(config.model)]
    below = height - config.frame_pose("ee")[2, 3]
    for _ in range(30):
        config.integrate(qpik.step(config, tasks, 0.01, [*limits, barrier]).dq)
        now = height - config.frame_pose("ee")[2, 3]
        assert now <= max(below - 0.004, 1e-3)  # up by about 5 mm a step, then held
        below = now
    assert below <= 1e-3


def test_a_barrier_that_does_not_declare_its_restoring_rows_is_refused() -> None:
    config, height, tasks = panda_below(0.03)
    undeclared = AbovePlane(config.model, "ee", height, back=0.005, declare=False)
    with pytest.raises(qpik.NonFiniteValue, match="inequality vector must be >= 0"):
        qpik.step(config, tasks, 0.01, [undeclared])
    beyond = AbovePlane(config.model, "ee", height, back=0.02)  # asks 2 cm, declares 5 mm
    with pytest.raises(qpik.NonFiniteValue, match="-restoring"):
        qpik.step(config, tasks, 0.01, [beyond])


@pytest.mark.parametrize(
    ("restoring", "error"),
    [(-1.0, qpik.InvalidParameter), (float("nan"), qpik.NonFiniteValue),
     ([0.1, 0.1], qpik.InvalidShape)],
)  # fmt: skip
def test_a_bad_restoring_is_refused(restoring: object, error: type) -> None:
    class Bad(qpik.Limit):
        def inequality(self, config, dt):
            return qpik.Inequality(np.zeros((1, config.model.nv)), np.zeros(1), None, restoring)

    config, _, tasks = panda_below(0.0)
    with pytest.raises(error, match="restoring"):
        qpik.step(config, tasks, 0.01, [Bad()])


def test_an_infeasible_restoring_row_relaxes_to_no_further_out_and_says_so() -> None:
    config, height, tasks = panda_below(0.03)
    barrier = AbovePlane(config.model, "ee", height, back=0.005)
    slow = qpik.JointVelocityLimit(config.model, 1e-3)  # 1e-5 rad a step: 5 mm is out of reach
    z = config.frame_pose("ee")[2, 3]
    result = qpik.step(config, tasks, 0.01, [slow, barrier])
    assert result.relaxed == (("AbovePlane", "plane"),)
    assert result.problem.inequality is not None
    assert result.problem.inequality.vector[0] == 0.0
    row = barrier.inequality(config, 0.01).matrix
    assert float((row @ result.dq)[0]) <= 1e-12  # no further out
    (entry,) = [entry for entry in result.active if entry.limit == "AbovePlane"]
    assert entry.relaxed and entry.bound == 0.0  # the binding report says so too
    assert str(entry) == "plane inequality (AbovePlane, relaxed)"
    assert not any(entry.relaxed for entry in result.active if entry.limit != "AbovePlane")
    config.integrate(result.dq)
    assert config.frame_pose("ee")[2, 3] >= z - 1e-9
    fine = qpik.step(config, tasks, 0.01, [qpik.JointVelocityLimit(config.model), barrier])
    assert fine.relaxed == ()
    assert not any(entry.relaxed for entry in fine.active)
