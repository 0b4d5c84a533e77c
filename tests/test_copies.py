"""Never silently wrong: copies and pickles of configurations, tasks and limits are exact and
independent; quaternions in q are checked; direct writes to data.qpos are synced on request."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
import pytest

import qpik

COPIES: dict[str, Callable[[Any], Any]] = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda value: pickle.loads(pickle.dumps(value)),
}


def run(config: qpik.Configuration, tasks: list[qpik.Task], limits: list[qpik.Limit]) -> Any:
    """Ten steps from ``config``: the configurations visited."""
    visited = []
    for _ in range(10):
        config.integrate(qpik.step(config, tasks, dt=0.01, limits=limits, damping=1e-2).dq)
        visited.append(config.q)
    return np.array(visited)


def quad_panda_problem() -> tuple[qpik.Configuration, list[qpik.Task], list[qpik.Limit]]:
    model = qpik.load_robot("quad_panda")
    config = qpik.Configuration(model)
    hand = qpik.PoseTask("arm1_ee", "site")
    target = config.frame_pose("arm1_ee")
    target[:3, 3] += [0.1, 0.05, -0.1]
    hand.set_target(target)
    tasks: list[qpik.Task] = [hand, qpik.PostureTask(model)]
    limits: list[qpik.Limit] = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model, 2.0)]
    return config, tasks, limits


@pytest.mark.parametrize("how", sorted(COPIES))
def test_copied_configuration_follows_its_own_state(how: str) -> None:
    """Before: a copy's frame_pose read the original's MjData (or a detached one) and froze."""
    config = quad_panda_problem()[0]
    config.frame_pose("arm1_ee")  # fill the frame cache before copying
    copied = COPIES[how](config)
    q = copied.q
    q[0] += 1.0
    copied.update(q)
    np.testing.assert_allclose(
        copied.frame_pose("arm1_ee")[:3, 3], config.frame_pose("arm1_ee")[:3, 3] + [1, 0, 0]
    )
    np.testing.assert_array_equal(config.q[0], qpik.Configuration(config.model).q[0])


@pytest.mark.parametrize("how", sorted(COPIES))
def test_copies_step_exactly_like_a_fresh_configuration_and_leave_the_original(how: str) -> None:
    config, tasks, limits = quad_panda_problem()
    fresh, fresh_tasks, fresh_limits = quad_panda_problem()
    config.frame_pose("arm1_ee")
    before = config.q
    copied, copied_tasks, copied_limits = COPIES[how]((config, tasks, limits))
    np.testing.assert_array_equal(
        run(copied, copied_tasks, copied_limits), run(fresh, fresh_tasks, fresh_limits)
    )
    np.testing.assert_array_equal(config.q, before)  # the original did not move
    again, again_tasks, again_limits = quad_panda_problem()
    np.testing.assert_array_equal(run(config, tasks, limits), run(again, again_tasks, again_limits))


def test_shallow_copy_shares_the_model_and_copies_the_state() -> None:
    config = quad_panda_problem()[0]
    config.frame_pose("arm1_ee")
    copied = copy.copy(config)
    assert copied.model is config.model and copied.data is not config.data
    q = copied.q
    q[1] += 1.0
    copied.update(q)
    assert copied.frame_pose("arm1_ee")[1, 3] == pytest.approx(
        config.frame_pose("arm1_ee")[1, 3] + 1
    )


def floating_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(
        """<mujoco><worldbody><body><freejoint name="root"/><geom size="0.1"/>
        <body pos="0 0 0.3"><joint name="neck" type="ball"/><geom size="0.05"/></body>
        </body></worldbody></mujoco>"""
    )


@pytest.mark.parametrize(("start", "joint"), [(3, "root"), (7, "neck")])
def test_zero_quaternions_are_refused(start: int, joint: str) -> None:
    model = floating_model()
    config = qpik.Configuration(model)
    q = config.q
    q[start : start + 4] = 0.0
    with pytest.raises(qpik.InvalidConfiguration, match=f"joint '{joint}'.*non-zero quaternion"):
        config.update(q)
    with pytest.raises(qpik.InvalidConfiguration):
        qpik.Configuration(model, q)
    np.testing.assert_array_equal(config.q, model.qpos0)  # unchanged by the refused update
    q[start : start + 4] = np.nan
    with pytest.raises(qpik.NonFiniteValue):
        config.update(q)


def test_non_unit_quaternions_are_normalised() -> None:
    model = floating_model()
    q = model.qpos0.copy()
    q[3:7] = [2.0, 0.0, 0.0, 2.0]
    q[7:11] = [0.0, 3.0, 0.0, 0.0]
    config = qpik.Configuration(model, q)
    np.testing.assert_allclose(config.q[3:7], [2**-0.5, 0, 0, 2**-0.5])
    np.testing.assert_allclose(config.q[7:11], [0, 1, 0, 0])
    posture = qpik.PostureTask(model, free_joints=True)
    posture.set_target(config.q)
    np.testing.assert_allclose(posture.error(config), 0.0, atol=1e-15)


def test_sync_after_writing_qpos_directly() -> None:
    config = qpik.Configuration(qpik.load_robot("panda"))
    before = config.frame_pose("ee")
    config.data.qpos[0] += 0.5
    np.testing.assert_array_equal(config.frame_pose("ee"), before)  # stale, as documented
    config.sync()
    assert not np.allclose(config.frame_pose("ee"), before)
    expected = qpik.Configuration(config.model, config.q).frame_pose("ee")
    np.testing.assert_allclose(config.frame_pose("ee"), expected)


@pytest.mark.parametrize("how", COPIES)
@pytest.mark.parametrize("compiled", [True, False])
def test_step_and_solve_results_copy_and_pickle_by_value(how: str, compiled: bool) -> None:
    """A multiprocessing worker can hand a result back: a compiled result leaves its plan."""
    config, tasks, limits = quad_panda_problem()
    solver = "daqp" if compiled else "quadprog"
    result = qpik.step(config, tasks, dt=0.01, limits=limits, solver=solver)
    assert isinstance(result.computed, qpik.compiled.CompiledStep) is compiled
    copied = COPIES[how](result)
    np.testing.assert_array_equal(copied.dq, result.dq)
    np.testing.assert_array_equal(copied.problem.jacobian, result.problem.jacobian)
    np.testing.assert_array_equal(copied.solution.dq, result.solution.dq)
    assert copied.active == result.active
    solved = qpik.solve(config, tasks[:1], limits=limits, solver=solver, max_iters=20)
    copied_solve = COPIES[how](solved)
    np.testing.assert_array_equal(copied_solve.q, solved.q)
    assert len(copied_solve.steps) == len(solved.steps) > 0
    assert [s.active for s in copied_solve.steps] == [s.active for s in solved.steps]
