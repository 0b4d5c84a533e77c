"""LowAccelerationTask and AccelerationLimit: the previous step a configuration keeps, what the
two do with it, and the smoothing and the bound they give."""

from __future__ import annotations

import copy
import pickle

import mujoco
import numpy as np
import pytest
from smoothing import acceleration_soak, noisy_hand
from test_compiled import PythonPose, assert_same_step

import qpik
from qpik import compiled
from qpik.solve import random_configuration

pytestmark = pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")


@pytest.fixture
def panda() -> mujoco.MjModel:
    return qpik.load_robot("panda")


def reaching(model: mujoco.MjModel, seed: int, task: qpik.PoseTask | None = None) -> qpik.PoseTask:
    """``task`` (a new PoseTask of "ee" by default) with a random reachable target."""
    task = qpik.PoseTask("ee") if task is None else task
    goal = qpik.Configuration(model, random_configuration(model, np.random.default_rng(seed)))
    task.set_target(goal.frame_pose("ee", "site"))
    return task


def test_a_configuration_keeps_the_step_it_integrated_and_update_forgets_it(
    panda: mujoco.MjModel,
) -> None:
    config = qpik.Configuration(panda)
    assert config.previous_dq is None  # fresh
    dq = np.linspace(-0.1, 0.1, panda.nv)
    config.integrate(dq)  # the core's integrate
    np.testing.assert_array_equal(config.previous_dq, dq)
    config.integrate(list(2 * dq))  # the Python one
    np.testing.assert_array_equal(config.previous_dq, 2 * dq)
    returned = config.previous_dq
    assert returned is not None
    returned[:] = 0.0  # a copy
    np.testing.assert_array_equal(config.previous_dq, 2 * dq)
    config.update(config.q)  # a jump, even to where it is
    assert config.previous_dq is None
    config.integrate(dq)
    config.sync()
    assert config.previous_dq is None


@pytest.mark.parametrize("how", [copy.copy, copy.deepcopy, lambda c: pickle.loads(pickle.dumps(c))])
def test_copies_keep_the_previous_step_and_their_own(panda: mujoco.MjModel, how: object) -> None:
    config = qpik.Configuration(panda)
    dq = np.full(panda.nv, 0.01)
    config.integrate(dq)
    copied = how(config)  # type: ignore[operator]
    np.testing.assert_array_equal(copied.previous_dq, dq)
    copied.integrate(-dq)
    np.testing.assert_array_equal(config.previous_dq, dq)
    np.testing.assert_array_equal(copied.previous_dq, -dq)


def test_on_a_fresh_configuration_the_task_and_the_limit_do_nothing(
    panda: mujoco.MjModel,
) -> None:
    task = reaching(panda, 0)
    alone = qpik.step(qpik.Configuration(panda), [task], 0.01)
    smooth = qpik.LowAccelerationTask(panda, cost=10.0)
    limit = qpik.AccelerationLimit(panda, 1e-3)
    for tasks, limits in (([task, smooth], []), ([task], [limit])):
        result = qpik.step(qpik.Configuration(panda), tasks, 0.01, limits)
        assert isinstance(result.computed, compiled.CompiledStep)
        np.testing.assert_allclose(result.dq, alone.dq, rtol=0, atol=1e-14)
    config = qpik.Configuration(panda)
    np.testing.assert_array_equal(smooth.residual(config).jacobian, 0.0)
    box = limit.yielding_bounds(config, 0.01, np.zeros(panda.nv), np.zeros(panda.nv))
    assert np.isneginf(box.lower).all() and np.isposinf(box.upper).all()


def test_the_tasks_term_is_the_weighted_change_of_step(panda: mujoco.MjModel) -> None:
    """½‖A Δq − b‖² = ½‖D (Δq − Δq_prev)‖² for any Δq."""
    rng = np.random.default_rng(1)
    cost = rng.uniform(0.1, 2.0, panda.nv)
    task = qpik.LowAccelerationTask(panda, cost=cost)
    config = qpik.Configuration(panda)
    previous = rng.normal(scale=0.05, size=panda.nv)
    config.integrate(previous)
    residual = task.residual(config)
    for _ in range(3):
        dq = rng.normal(scale=0.05, size=panda.nv)
        term = 0.5 * np.sum((residual.jacobian @ dq - residual.target) ** 2)
        assert term == pytest.approx(0.5 * np.sum((cost * (dq - previous)) ** 2), rel=1e-12)


def test_the_compiled_solve_records_the_steps_as_the_python_loop(panda: mujoco.MjModel) -> None:
    """The core's solve loop records each step it integrates (and forgets it at a restart and
    at the end, as update does): the same trajectories as the Python loop."""
    smooth = qpik.LowAccelerationTask(panda, cost=0.5)
    limits = [qpik.JointPositionLimit(panda), qpik.AccelerationLimit(panda, 50.0)]
    results = []
    for pose in (reaching(panda, 2), reaching(panda, 2, PythonPose("ee"))):
        config = qpik.Configuration(panda)
        config.integrate(np.full(panda.nv, 0.01))
        options = dict(tol=1e-9, max_iters=120, restarts=2, seed=3)
        results.append(qpik.solve(config, [pose, smooth], limits, **options))  # type: ignore[arg-type]
        assert config.previous_dq is None
    ours, theirs = results
    assert ours.attempts == theirs.attempts > 1
    np.testing.assert_allclose(ours.trajectory, theirs.trajectory, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ours.displacements, theirs.displacements, rtol=0, atol=1e-9)


def test_low_acceleration_halves_the_noisy_hands_acceleration_for_little_error() -> None:
    """5 mm Gaussian noise on a humanoid hand's targets: the 95th percentile of the joints'
    acceleration falls by at least 50 %, the mean tracking error (to the targets given, and to
    the targets without noise) grows by at most 10 %."""
    rough, smooth = noisy_hand(300, None), noisy_hand(300, cost=0.5)
    assert smooth.acceleration_p95 <= 0.5 * rough.acceleration_p95
    assert smooth.error <= 1.1 * rough.error
    assert smooth.clean_error <= 1.1 * rough.clean_error


@pytest.mark.parametrize("robot", ["panda", "humanoid"])
def test_the_acceleration_limit_holds_over_a_soak_without_refusal(robot: str) -> None:
    """Random targets with position, velocity and acceleration limits: no step refused, every
    DOF whose bound was not relaxed within a dt² of its change, every relaxed one held at the
    other limits' nearest point, and the other limits kept."""
    found = acceleration_soak(robot, 1000)
    assert found.refusals == 0 and found.compiled == found.steps
    assert found.excess <= 1e-9
    assert found.relaxed_dofs > 0  # the rule was exercised (near the range ends)
    assert found.pinned <= 1e-12
    assert found.other_violation <= 1e-9


def test_where_the_velocity_limit_shrank_the_bound_gives_way(panda: mujoco.MjModel) -> None:
    """After a step of 0.02 rad per joint, a velocity limit of 1 rad/s (0.01 per step) cannot be
    reached at 1 rad/s²: the bound is widened to the velocity limit's nearest point, the step
    is held there, and it is feasible; the compiled step is the reference's."""
    config = qpik.Configuration(panda)
    config.integrate(np.full(panda.nv, 0.02))
    limit = qpik.AccelerationLimit(panda, 1.0)
    limits = [qpik.JointVelocityLimit(panda, 1.0), limit]
    result = assert_same_step(config, [reaching(panda, 4)], limits)
    box = result.problem.bounds[1]
    assert box is not None
    np.testing.assert_allclose(box.lower, 0.01, rtol=0, atol=1e-15)
    np.testing.assert_allclose(result.dq[limit.dofs], 0.01, rtol=0, atol=1e-12)


class MissingLimit(qpik.Limit):
    """A custom yielding limit whose box misses the others'."""

    def yielding_bounds(
        self, config: qpik.Configuration, dt: float, lower: np.ndarray, upper: np.ndarray
    ) -> qpik.Bounds:
        return qpik.Bounds(np.array([0]), np.array([1.0]), np.array([2.0]))


def test_a_custom_yielding_box_must_meet_the_others(panda: mujoco.MjModel) -> None:
    limits = [qpik.JointVelocityLimit(panda, 1.0), MissingLimit()]
    with pytest.raises(qpik.QpikError, match="must meet the other limits' box"):
        qpik.step(qpik.Configuration(panda), [reaching(panda, 5)], 0.01, limits)


def test_the_limit_takes_a_scalar_an_array_or_a_mapping() -> None:
    model = qpik.load_robot("humanoid")
    hinges = qpik.AccelerationLimit(model, 10.0)
    assert len(hinges.dofs) == model.nv - 6 and (hinges.max_acceleration == 10.0).all()
    each = qpik.AccelerationLimit(model, np.arange(model.nv, dtype=float))
    np.testing.assert_array_equal(each.dofs, np.arange(model.nv))
    root = qpik.AccelerationLimit(model, {"root": (2.0, 5.0)})
    np.testing.assert_array_equal(root.max_acceleration, [2.0] * 3 + [5.0] * 3)
    with pytest.raises(qpik.InvalidParameter, match=r"linear \[m/s²\]"):
        qpik.AccelerationLimit(model, {"root": 2.0})
    with pytest.raises(qpik.InvalidShape, match="max_acceleration"):
        qpik.AccelerationLimit(model, [1.0, 2.0])
    with pytest.raises(qpik.InvalidParameter, match=">= 0"):
        qpik.AccelerationLimit(model, -np.ones(model.nv))
