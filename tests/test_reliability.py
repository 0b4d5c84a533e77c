"""Short versions of the soak and reliability benchmarks, and solver failures reported clearly."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import solver_params
from stress import fuzz, soak

import qpik


@pytest.mark.parametrize("robot", qpik.bundled_robots())
def test_short_soak_keeps_limits_finite_values_and_flat_memory(robot: str) -> None:
    report = soak(robot, steps=1500, seed=1)
    assert report.position_violation <= 1e-9
    assert report.velocity_violation <= 1e-9
    assert report.non_finite == 0
    assert report.rss_end_mb - report.rss_start_mb < 20.0


def test_short_fuzz_raises_only_qpik_errors_and_returns_only_sound_steps() -> None:
    report = fuzz(trials=400, seed=2)
    assert not [o for o in report.outcomes if "not a QpikError" in o], report.outcomes
    assert not [o for o in report.outcomes if o.startswith("valid input refused")], report.outcomes
    assert report.violations == 0 and report.non_finite == 0
    assert report.outcomes["finite step returned"] >= 50
    for kind in ("copies", "foreign", "malformed", "extreme", "zero-DOF"):
        assert report.broken[kind] >= 20, report.broken
    assert not report.outcomes["foreign: accepted"] and not report.outcomes["malformed: accepted"]
    assert sum(report.outcomes.values()) == 400


class Contradiction(qpik.Limit):
    """A limit no step can meet: joint1's step equal to both 0.1 and -0.1."""

    def equality(self, config: qpik.Configuration, dt: float) -> qpik.limits.limit.Equality:
        matrix = np.zeros((2, config.model.nv))
        matrix[:, 0] = 1.0
        return qpik.limits.limit.Equality(matrix, np.array([0.1, -0.1]))


@pytest.mark.parametrize("solver", solver_params())
def test_infeasible_qp_raises_no_solution_found_with_problem_and_status(solver: str) -> None:
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    task = qpik.PoseTask("ee")
    task.set_target_from_configuration(config)
    with pytest.raises(qpik.NoSolutionFound, match=solver) as info:
        qpik.step(config, [task], 0.01, limits=[Contradiction()], solver=solver)
    assert info.value.solver == solver and info.value.status
    assert info.value.problem.equality is not None
    np.testing.assert_array_equal(info.value.problem.equality.vector, [0.1, -0.1])


def test_configurations_far_outside_their_range_come_back(panda: mujoco.MjModel) -> None:
    q = panda.jnt_range[:, 1] + 1.0
    with pytest.warns(qpik.OutsideJointRange, match="7 joints: joint1 = "):
        config = qpik.Configuration(panda, q)
    posture = qpik.PostureTask(panda, cost=1.0)
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda, 0.3)]
    outside = [limits[0].range_violation(config.q)]
    for _ in range(400):
        config.integrate(qpik.step(config, [posture], 0.01, limits=limits).dq)
        outside.append(limits[0].range_violation(config.q))
    assert np.all(np.diff(outside) <= 1e-15) and outside[-1] == 0.0
