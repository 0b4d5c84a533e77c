"""solve(): the seed's worked example, tolerances, and what it records."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import arm_in_a_box

import qpik
from qpik.qp.backends.daqp import BACKEND as DAQP
from qpik.qp.backends.daqp import qp_daqp
from qpik.qp.backends.qpsolvers import qp_qpsolvers
from qpik.solve import random_configuration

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
    assert np.any(result.error_history[-2] > 1e-6), "the step before was not converged"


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


def test_lean_daqp_path_equals_the_qpsolvers_path(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(11)
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda)]
    bound = 0
    for _ in range(20):
        config = qpik.Configuration(panda, random_configuration(panda, rng))
        task = qpik.PoseTask("ee")
        task.set_target_from_configuration(
            qpik.Configuration(panda, random_configuration(panda, rng))
        )
        posture = qpik.PostureTask(panda, cost=0.05)
        for given in ((), limits):
            problem = qpik.step(config, [task, posture], dt=0.01, limits=given).problem
            lean = qp_daqp(problem).dq
            generic = qp_qpsolvers(problem, "daqp", **DAQP.options).dq
            np.testing.assert_allclose(lean, generic, atol=1e-9)
            bound += bool(given) and bool(np.any((lean <= problem.lower) | (lean >= problem.upper)))
    assert bound >= 10, "the limited problems must bind"


def random_targets(model: mujoco.MjModel, count: int) -> list[np.ndarray]:
    rng = np.random.default_rng(12)
    config = qpik.Configuration(model)
    targets = []
    for _ in range(count):
        config.update(random_configuration(model, rng))
        targets.append(config.frame_pose("ee", "site"))
    return targets


@pytest.mark.parametrize("name", ["panda", "ur5e"])
def test_restarted_solve_meets_both_tolerances_within_limits(name: str) -> None:
    model = qpik.load_robot(name)
    limits = [qpik.JointPositionLimit(model)]
    seed_q = model.jnt_range.mean(axis=1)
    task = qpik.PoseTask("ee")
    converged = 0
    for index, target in enumerate(random_targets(model, 15)):
        task.set_target(target)
        config = qpik.Configuration(model, seed_q)
        result = qpik.solve(
            config,
            [task],
            limits,
            damping=1e-3,
            position_tol=1e-5,
            orientation_tol=1e-4,
            max_iters=600,
            restarts=20,
            seed=index,
        )
        assert limits[0].range_violation(result.q) == 0.0
        np.testing.assert_array_equal(config.q, result.q)
        error = task.error(qpik.Configuration(model, result.q))
        if result.converged:
            converged += 1
            assert np.linalg.norm(error[:3]) <= 1e-5 and np.linalg.norm(error[3:]) <= 1e-4
        else:
            assert np.linalg.norm(error[:3]) > 1e-5 or np.linalg.norm(error[3:]) > 1e-4
    assert converged >= 12


def test_same_seed_same_result_and_the_best_when_out_of_budget(panda: mujoco.MjModel) -> None:
    limits = [qpik.JointPositionLimit(panda)]
    task = qpik.PoseTask("ee")
    task.set_target(random_targets(panda, 1)[0])
    runs = [
        qpik.solve(qpik.Configuration(panda), [task], limits, max_iters=120, restarts=5, seed=3)
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    assert runs[0].iterations == runs[1].iterations
    short = qpik.solve(qpik.Configuration(panda), [task], limits, max_iters=2, restarts=3, seed=3)
    assert not short.converged and short.iterations == 2
    start = qpik.solve(qpik.Configuration(panda), [task], limits, max_iters=0)
    assert short.error_history[-1].max() < start.error_history[-1].max()
    timed = qpik.solve(qpik.Configuration(panda), [task], limits, max_time=1e-6, restarts=9)
    assert not timed.converged and timed.iterations <= 1
    with pytest.raises(qpik.InvalidParameter, match="restarts"):
        qpik.solve(qpik.Configuration(panda), [task], restarts=-1)
    with pytest.raises(qpik.InvalidParameter, match="max_time"):
        qpik.solve(qpik.Configuration(panda), [task], max_time=0.0)


def test_restart_counts_and_the_returned_attempt_agree(panda: mujoco.MjModel) -> None:
    task = qpik.PoseTask("ee")
    target = np.eye(4)
    target[:3, 3] = [3.0, 0.0, 0.5]  # out of reach: every attempt stalls
    task.set_target(target)
    result = qpik.solve(
        qpik.Configuration(panda),
        [task],
        [qpik.JointPositionLimit(panda)],
        max_iters=200,
        restarts=3,
        seed=1,
    )
    assert not result.converged and result.attempts >= 2
    assert result.total_iterations <= 200 and result.iterations <= result.total_iterations
    assert result.error_history.shape == (result.iterations + 1, 2)
    assert result.trajectory.shape == (result.iterations + 1, 7)
    assert result.displacements.shape == (result.iterations, 7)


def test_max_step_is_a_trust_region_on_every_step(panda: mujoco.MjModel) -> None:
    task = qpik.PoseTask("ee")
    task.set_target(random_targets(panda, 3)[2])
    limits = [qpik.JointPositionLimit(panda)]
    free = qpik.solve(qpik.Configuration(panda), [task], limits, max_iters=50)
    assert np.abs(free.displacements).max() > 0.3
    held = qpik.solve(qpik.Configuration(panda), [task], limits, max_iters=50, max_step=0.3)
    assert np.abs(held.displacements).max() <= 0.3 + 1e-12
    with pytest.raises(qpik.InvalidParameter, match="max_step"):
        qpik.solve(qpik.Configuration(panda), [task], max_step=-1.0)


def test_progress_is_called_after_every_step_of_every_attempt(panda: mujoco.MjModel) -> None:
    limits = [qpik.JointPositionLimit(panda)]
    task = qpik.PoseTask("ee")
    task.set_target(random_targets(panda, 1)[0])
    calls: list[tuple[int, tuple[float, float]]] = []
    result = qpik.solve(
        qpik.Configuration(panda),
        [task],
        limits,
        max_iters=150,
        restarts=5,
        seed=3,
        max_step=None,
        progress=lambda k, errors: calls.append((k, errors)),
    )
    assert result.attempts > 1, "the count runs on through the restarts"
    assert [k for k, _ in calls] == list(range(1, result.total_iterations + 1))
    last = calls[-result.iterations :] if result.iterations else []
    np.testing.assert_array_equal([e for _, e in last], result.error_history[-len(last) :])
    plain = qpik.solve(
        qpik.Configuration(panda), [task], limits, max_iters=150, restarts=5, seed=3, max_step=None
    )
    np.testing.assert_allclose(plain.q, result.q, rtol=0, atol=1e-9)  # compiled, the same path


def test_step_and_solve_take_their_options_by_keyword(panda: mujoco.MjModel) -> None:
    """step(config, tasks, dt, limits) and solve(config, tasks, limits) by position; no more."""
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    task.set_target(config.frame_pose("ee"))
    limits = [qpik.JointPositionLimit(panda)]
    qpik.step(config, [task], 0.01, limits)
    qpik.solve(config, [task], limits, dt=0.01)
    with pytest.raises(TypeError, match="positional"):
        qpik.step(config, [task], 0.01, limits, 1e-2)  # type: ignore[misc]
    with pytest.raises(TypeError, match="positional"):
        qpik.solve(config, [task], limits, 0.01)  # type: ignore[misc]


def test_with_a_time_budget_the_defaults_solve_far_targets(panda: mujoco.MjModel) -> None:
    """The TRAC-IK protocol's call, nothing else given: restarts and a trust region by default."""
    limits = [qpik.JointPositionLimit(panda)]
    solved = 0
    for i, target in enumerate(random_targets(panda, 20)):
        task = qpik.PoseTask("ee")
        task.set_target(target)
        result = qpik.solve(
            qpik.Configuration(panda), [task], limits, tol=1e-5, max_time=0.05, seed=i
        )
        solved += result.converged
        assert limits[0].range_violation(result.q) == 0.0
    assert solved >= 19
    task = qpik.PoseTask("ee")
    task.set_target(random_targets(panda, 1)[0])
    descent = qpik.solve(qpik.Configuration(panda), [task], limits, max_iters=50)
    assert descent.attempts == 1, "without a time budget, one repeatable descent"


class PythonPose(qpik.PoseTask):
    """A subclass: solve() takes the Python loop."""


def test_an_attempt_without_a_solution_fails_and_the_next_restart_goes_on() -> None:
    """Before: solve() raised NoSolutionFound on 1 in 95 random reachable targets of this Panda
    (from rng 0, seed 13, restarts=20), where a restart began deep in the box."""
    model, limits, inside = arm_in_a_box()
    assert limits[1].distances(qpik.Configuration(model, inside)).max() < -0.03
    home = qpik.PoseTask("ee")
    home.set_target(qpik.Configuration(model).frame_pose("ee"))
    with pytest.raises(qpik.NoSolutionFound):  # each pair asks to leave the box, the ranges bar it
        qpik.step(qpik.Configuration(model, inside), [home], 0.01, limits)
    results = []
    for task in (home, PythonPose("ee")):  # the compiled and the Python loop
        task.set_target(home.transform_target_to_world)
        alone = qpik.solve(qpik.Configuration(model, inside), [task], limits)
        assert (alone.converged, alone.attempts, alone.failed_attempts) == (False, 1, 1)
        assert alone.iterations == 0
        np.testing.assert_array_equal(alone.q, inside)
        results.append(
            qpik.solve(qpik.Configuration(model, inside), [task], limits, restarts=5, seed=0)
        )
    ours, theirs = results
    assert ours.converged and ours.attempts > 1 and ours.failed_attempts == 1
    assert (ours.attempts, ours.iterations, ours.total_iterations, ours.failed_attempts) == (
        theirs.attempts,
        theirs.iterations,
        theirs.total_iterations,
        theirs.failed_attempts,
    )
    np.testing.assert_allclose(ours.trajectory, theirs.trajectory, rtol=0, atol=1e-9)
