"""qpik.Stepper takes the steps of qpik.step + Configuration.integrate, bound once."""

from __future__ import annotations

import zlib
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
import pytest
from test_compiled import LIMITS, ROBOT_FRAMES, PythonPose, base_heading, near_pose, random_tasks

import qpik
from qpik.solve import random_configuration

pytestmark = pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # near the ends

TOL = 1e-12
DT = 0.01


def humanoid_tasks(config: qpik.Configuration, rng: np.random.Generator) -> list[qpik.Task]:
    """A hand moving, the feet held, the centre of mass over them, a posture on the joints."""
    model = config.model
    hand = qpik.PoseTask("right_hand", "site", orientation_cost=0.5)
    hand.set_target(near_pose(config, "right_hand", "site", rng, 0.1))
    tasks: list[qpik.Task] = [hand]
    for foot in ("left_foot", "right_foot"):
        held = qpik.PoseTask(foot, "site", 10.0, 10.0)
        held.set_target_from_configuration(config)
        tasks.append(held)
    com = qpik.ComTask(cost=[1.0, 1.0, 0.0])
    com.set_target(config.data.subtree_com[0])
    tasks += [com, qpik.PostureTask(model, cost=[0.0] * 6 + [1e-3] * (model.nv - 6))]
    return tasks


def setup(robot: str, limits: str, seed: str) -> tuple[qpik.Configuration, list[Any], list[Any]]:
    """A configuration, random tasks and the named limits (a differential-drive base's too)."""
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(zlib.crc32(seed.encode()))
    config = qpik.Configuration(model)
    if robot == "humanoid":
        return config, humanoid_tasks(config, rng), LIMITS[limits](model)
    config.update(random_configuration(model, rng))
    tasks = random_tasks(config, ROBOT_FRAMES[robot], rng)
    chosen = LIMITS[limits](model)
    if robot == "diffdrive_arm":
        tasks.append(base_heading(model, rng, 1))
        chosen.append(qpik.DiffDriveBase(model))
    return config, tasks, chosen


def changes(tasks: list[Any], rng: np.random.Generator, k: int, config: qpik.Configuration) -> None:
    """Between steps: a new pose target, a new cost, a new gain, as a control loop sets them."""
    pose = tasks[0]
    if k % 4 == 1:
        pose.set_target(near_pose(config, pose.frame, pose.kind, rng, 0.2))
    if k % 5 == 2:
        pose.position_cost = rng.uniform(0.5, 2.0)
    if k % 7 == 3:
        tasks[-1].gain = rng.uniform(0.2, 1.0)


def assert_same_loop(
    robot: str,
    limits: str,
    steps: int = 16,
    make: Callable[[list[Any]], list[Any]] = lambda tasks: tasks,
    **options: Any,
) -> qpik.Stepper:
    """A Stepper's loop and the loop of step + integrate, from the same start with the same
    changes between steps, move alike to TOL (every fourth step is not integrated)."""
    config, tasks, chosen = setup(robot, limits, f"stepper {robot} {limits}")
    tasks = make(tasks)
    twin = qpik.Configuration(config.model, config.q)
    stepper = qpik.Stepper(config, tasks, chosen, dt=DT, **options)
    rng = np.random.default_rng(1)
    for k in range(steps):
        changes(tasks, rng, k, twin)
        integrate = k % 4 != 3
        dq = stepper.step(integrate=integrate)
        result = qpik.step(twin, tasks, DT, chosen, **options)
        if integrate:
            twin.integrate(result.dq)
        np.testing.assert_allclose(dq, result.dq, rtol=0, atol=TOL)
        np.testing.assert_allclose(config.q, twin.q, rtol=0, atol=TOL)
        ours = stepper.result
        np.testing.assert_allclose(ours.dq, result.dq, rtol=0, atol=TOL)
        for mine, theirs in zip(ours.task_errors, result.task_errors, strict=True):
            np.testing.assert_allclose(mine, theirs, rtol=0, atol=TOL)
        assert [str(a) for a in ours.active] == [str(a) for a in result.active]
        assert ours.solver == result.solver and ours.status == result.status
    return stepper


@pytest.mark.parametrize("limits", list(LIMITS))
@pytest.mark.parametrize("robot", [*ROBOT_FRAMES, "humanoid"])
def test_a_stepper_moves_as_step_and_integrate(robot: str, limits: str) -> None:
    stepper = assert_same_loop(robot, limits)
    assert stepper._plan is not None  # the compiled path took these steps


@pytest.mark.parametrize("damping", [0.0, "adaptive", qpik.AdaptiveDamping(0.05, 0.2)])
def test_every_damping_steps_as_step(damping: object) -> None:
    assert_same_loop("panda", "binding", steps=8, damping=damping)


@pytest.mark.parametrize("solver", ["osqp", "quadprog"])
def test_other_solvers_step_by_the_python_path_as_step(solver: str) -> None:
    stepper = assert_same_loop("ur5e", "binding", steps=6, solver=solver)
    assert stepper._plan is None


def test_a_custom_task_steps_by_the_python_path_as_step() -> None:
    def custom(tasks: list[Any]) -> list[Any]:
        pose = tasks[0]
        python = PythonPose(pose.frame, pose.kind, gain=pose.gain)
        python.set_target(pose.transform_target_to_world)
        return [python, *tasks[1:]]

    stepper = assert_same_loop("panda", "loose", steps=6, make=custom)
    assert stepper._plan is None


def test_strict_priorities_step_as_step() -> None:
    def levels(tasks: list[Any]) -> list[Any]:
        return [tasks[0].at_priority(0), *(task.at_priority(1) for task in tasks[1:])]

    assert_same_loop("panda", "binding", steps=8, make=levels)


class Refusing:
    """A plan's core whose DAQP solves nothing: the stepper must step in Python."""

    def __init__(self, core: Any) -> None:
        self.core = core

    def step_integrate(self, *arguments: Any) -> bool:
        return False

    def __getattr__(self, name: str) -> Any:
        return getattr(self.core, name)


def test_a_step_the_cores_daqp_fails_is_taken_in_python(panda: mujoco.MjModel) -> None:
    config, tasks, limits = setup("panda", "binding", "refused")
    twin = qpik.Configuration(panda, config.q)
    stepper = qpik.Stepper(config, tasks, limits, dt=DT)
    stepper.step(integrate=False)
    assert stepper._plan is not None
    stepper._plan.core = Refusing(stepper._plan.core)
    dq = stepper.step()
    expected = qpik.step(twin, tasks, DT, limits)
    twin.integrate(expected.dq)
    np.testing.assert_allclose(dq, expected.dq, rtol=0, atol=TOL)
    np.testing.assert_array_equal(config.q, twin.q)
    assert stepper.result.problem is not None and stepper.result.dq is dq


def test_the_result_describes_the_last_step(panda: mujoco.MjModel) -> None:
    config, tasks, limits = setup("panda", "binding", "result")
    stepper = qpik.Stepper(config, tasks, limits, dt=DT)
    with pytest.raises(qpik.InvalidParameter, match="has not stepped yet"):
        stepper.result  # noqa: B018
    first = stepper.step()
    kept = stepper.result
    assert stepper.result is kept  # made once per step
    second = stepper.step()
    assert not np.array_equal(first, second)
    np.testing.assert_array_equal(kept.dq, first)  # an old result is not overwritten
    np.testing.assert_array_equal(stepper.result.dq, second)
    first[:] = 0.0  # the returned dq is the caller's: the result keeps its own
    assert np.any(kept.dq != 0.0)


def test_steppers_of_one_plan_keep_their_own_records(panda: mujoco.MjModel) -> None:
    config, tasks, limits = setup("panda", "loose", "records")
    first, second = (qpik.Stepper(config, tasks, limits, dt=DT) for _ in range(2))
    for _ in range(3):  # alternately: the core writes each step into its own stepper's record
        mine = first.step()
        theirs = second.step()
        assert first._plan is second._plan and not np.array_equal(mine, theirs)
        np.testing.assert_array_equal(first.result.dq, mine)
        np.testing.assert_array_equal(second.result.dq, theirs)


@pytest.mark.parametrize(
    ("arguments", "error", "message"),
    [
        ({"dt": 0.0}, qpik.InvalidParameter, "dt must be > 0"),
        ({"dt": 1e-12}, qpik.InvalidParameter, "dt must be >="),
        ({"dt": float("nan")}, qpik.NonFiniteValue, "dt must be finite"),
        ({"dt": DT, "damping": -1.0}, qpik.InvalidParameter, "damping"),
        ({"dt": DT, "damping": "x"}, qpik.InvalidParameter, "damping"),
        ({"dt": DT, "solver": "nope"}, qpik.InvalidParameter, "nope"),
        ({"dt": DT, "limits": [1]}, qpik.InvalidParameter, "limits must hold"),
        ({"dt": DT, "tasks": "ee"}, qpik.InvalidParameter, "tasks must be a list"),
        ({"dt": DT, "config": "q"}, qpik.InvalidParameter, "config must be"),
    ],
)
def test_bad_arguments_raise_as_step_does_when_made(
    panda: mujoco.MjModel, arguments: dict[str, Any], error: type, message: str
) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    task.set_target_from_configuration(config)
    given: dict[str, Any] = {"config": config, "tasks": [task], "limits": [], **arguments}
    with pytest.raises(error, match=message) as ours:
        qpik.Stepper(given.pop("config"), given.pop("tasks"), given.pop("limits"), **given)
    given = {"config": config, "tasks": [task], "limits": [], **arguments}
    with pytest.raises(error) as theirs:
        qpik.step(
            given.pop("config"), given.pop("tasks"), given.pop("dt"), given.pop("limits"), **given
        )
    assert str(ours.value) == str(theirs.value)


def test_another_models_task_is_refused_when_made(panda: mujoco.MjModel) -> None:
    other = qpik.load_robot("ur5e")
    with pytest.raises(qpik.InvalidParameter, match="belongs to another model"):
        qpik.Stepper(qpik.Configuration(panda), [qpik.PostureTask(other)], dt=DT)


def test_a_missing_target_raises_at_the_step_then_steps_once_set(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    stepper = qpik.Stepper(config, [task, qpik.PostureTask(panda)], dt=DT)
    with pytest.raises(qpik.QpikError) as ours:
        stepper.step()
    with pytest.raises(qpik.QpikError) as theirs:
        qpik.step(config, [task, qpik.PostureTask(panda)], DT)
    assert type(ours.value) is type(theirs.value) and str(ours.value) == str(theirs.value)
    task.set_target(near_pose(config, "ee", "site", np.random.default_rng(0), 0.1))
    stepper.step()
    assert stepper._plan is not None


def test_a_changed_frame_rebuilds_the_plan(panda: mujoco.MjModel) -> None:
    config, tasks, limits = setup("panda", "loose", "frame")
    twin = qpik.Configuration(panda, config.q)
    stepper = qpik.Stepper(config, tasks, limits, dt=DT)
    twin.integrate(stepper.step())
    first = stepper._plan
    tasks[0].frame, tasks[0].kind = "link5", "body"
    dq = stepper.step()
    assert stepper._plan is not first
    np.testing.assert_allclose(dq, qpik.step(twin, tasks, DT, limits).dq, rtol=0, atol=TOL)
