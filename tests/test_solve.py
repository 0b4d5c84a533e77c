"""solve(): the seed's worked example, tolerances, and what it records."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import qpik

SEED_START = np.array([0.3, -0.5])
SEED_TARGET = np.array([3.5, 1.0, 0.0])


def seed_example(method: str, damping: float = 1e-2, gain: float = 1.0) -> qpik.SolveResult:
    """The seed's planar 2-link arm (L1 = 2, L2 = 2.5) from (0.3, -0.5) rad to (3.5, 1.0) m."""
    model = qpik.load_robot("planar_2link")
    config = qpik.Configuration(model, SEED_START)
    task = qpik.PoseTask("ee", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0, gain=gain)
    target = np.eye(4)
    target[:3, 3] = SEED_TARGET
    task.set_target(target)
    return qpik.solve(config, [task], damping=damping, method=method, tol=1e-4, max_iters=200)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("method", "damping", "gain"), [("qp", 1e-2, 1.0), ("dls", 0.1, 1.0), ("pinv", 0.0, 0.8)]
)
def test_seed_worked_example_converges(
    method: str, damping: float, gain: float, record_property: pytest.RecordProperty
) -> None:
    result = seed_example(method, damping, gain)
    record_property("iterations", result.iterations)
    print(
        f"seed example, {method} (damping {damping}, gain {gain}): {result.iterations} iterations"
    )
    assert result.converged
    assert result.error_history[-1, 0] < 1e-4
    x = 2.0 * np.cos(result.q[0]) + 2.5 * np.cos(result.q.sum())
    y = 2.0 * np.sin(result.q[0]) + 2.5 * np.sin(result.q.sum())
    assert np.hypot(x - 3.5, y - 1.0) < 1e-4
    assert 1 <= result.iterations < 200


def test_solve_records_its_path(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    target = config.frame_pose("ee", "site")
    target[:3, 3] += [0.1, 0.1, 0.1]
    task.set_target(target)
    start = config.q
    result = qpik.solve(config, [task], limits=[qpik.JointVelocityLimit(panda)], tol=1e-6)
    assert result.converged
    n = result.iterations
    assert result.trajectory.shape == (n + 1, 7) and result.displacements.shape == (n, 7)
    assert result.error_history.shape == (n + 1, 2) and result.step_times.shape == (n,)
    np.testing.assert_array_equal(result.trajectory[0], start)
    np.testing.assert_allclose(
        result.trajectory[1:] - result.trajectory[:-1], result.displacements, atol=1e-15
    )
    np.testing.assert_array_equal(config.q, result.q)
    assert np.all(result.error_history[-1] <= 1e-6)
    assert np.all(result.error_history[-2] > 1e-6)


def test_separate_tolerances_and_budget(panda: mujoco.MjModel) -> None:
    task = qpik.PoseTask("ee", gain=0.5)
    target = qpik.Configuration(panda).frame_pose("ee", "site")
    target[:3, 3] += [0.2, 0.0, 0.0]
    task.set_target(target)
    limits = [qpik.JointVelocityLimit(panda)]
    tight = qpik.solve(qpik.Configuration(panda), [task], limits, tol=1e-8)
    loose = qpik.solve(
        qpik.Configuration(panda), [task], limits, position_tol=1e-2, orientation_tol=1e-3
    )
    assert tight.converged and loose.converged and loose.iterations < tight.iterations
    assert loose.error_history[-1, 0] <= 1e-2 and loose.error_history[-1, 1] <= 1e-3
    assert loose.error_history[-2, 0] > 1e-2 or loose.error_history[-2, 1] > 1e-3
    short = qpik.solve(qpik.Configuration(panda), [task], limits, max_iters=3)
    assert not short.converged and short.iterations == 3
    with pytest.raises(qpik.InvalidParameter, match="PoseTask"):
        qpik.solve(qpik.Configuration(panda), [qpik.PostureTask(panda)])
    with pytest.raises(qpik.InvalidParameter, match="max_iters"):
        qpik.solve(qpik.Configuration(panda), [task], max_iters=-1)
    with pytest.raises(qpik.InvalidParameter, match="position_tol"):
        qpik.solve(qpik.Configuration(panda), [task], position_tol=0.0)
