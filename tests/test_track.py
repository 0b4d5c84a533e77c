"""qpik.track: the frame loop in the core against the Python loop of set_target, step and
integrate, its Trajectory, and its checks of the targets."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable

import mujoco
import numpy as np
import pytest
from helpers import arm_in_a_box, longest_pause, seconds_to_interrupt

import qpik
from qpik import compiled
from qpik.step import step_options
from qpik.track import _retry

DT = 0.01


class PythonPose(qpik.PoseTask):
    """Not a built-in: a track with it takes the Python reference path."""


class PythonSpeeds(qpik.JointVelocityLimit):
    """Not a built-in either."""


def circle(home: np.ndarray, frames: int, radius: float) -> np.ndarray:
    """``frames`` poses of ``home`` moved along a circle of ``radius`` [m]."""
    angles = np.linspace(0.0, 2 * np.pi, frames)
    poses = np.repeat(home[None], frames, axis=0)
    poses[:, 0, 3] += radius * (np.cos(angles) - 1.0)
    poses[:, 1, 3] += radius * np.sin(angles)
    return poses


def panda_case() -> tuple[qpik.Configuration, list, dict, list]:
    """Panda pose + posture at speeds that bind, the posture's target moving too."""
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    ee = qpik.PoseTask("ee")
    posture = qpik.PostureTask(model, cost=1e-2)
    frames = 40
    postures = np.repeat(config.q[None], frames, axis=0)
    postures[:, 0] += np.linspace(0.0, 0.5, frames)
    targets = {ee: circle(config.frame_pose("ee"), frames, 0.3), posture: postures}
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model, 0.5)]
    return config, [ee, posture], targets, limits


def humanoid_case() -> tuple[qpik.Configuration, list, dict, list]:
    """Humanoid: a hand moving, feet held, the CoM's target moving, at two priorities."""
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    hand = qpik.PoseTask("right_hand", "site", orientation_cost=0.0)
    feet = [qpik.PoseTask(f, "site", 10.0, 10.0) for f in ("left_foot", "right_foot")]
    for foot in feet:
        foot.set_target_from_configuration(config)
    com = qpik.ComTask(cost=[1.0, 1.0, 0.0])
    frames = 30
    points = np.repeat(config.data.subtree_com[0][None], frames, axis=0)
    points[:, 1] += np.linspace(0.0, 0.05, frames)
    posture = qpik.PostureTask(model, cost=[0.0] * 6 + [1e-3] * (model.nv - 6), priority=1)
    targets = {hand: circle(config.frame_pose("right_hand"), frames, 0.25), com: points}
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    return config, [hand, *feet, com, posture], targets, limits


CASES: dict[str, Callable[[], tuple[qpik.Configuration, list, dict, list]]] = {
    "panda": panda_case,
    "humanoid": humanoid_case,
}


def python_loop(
    config: qpik.Configuration, tasks: list, targets: dict, limits: list, steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[set[str]]]:
    """The loop track stands for: q, dq and the error norms after each frame, the limits bound."""
    q, dq, errors, bound = [], [], [], []
    for frame in range(len(next(iter(targets.values())))):
        for task, rows in targets.items():
            task.set_target(rows[frame])
        names: set[str] = set()
        for _ in range(steps):
            result = qpik.step(config, tasks, DT, limits)
            config.integrate(result.dq)
            names |= {active.limit for active in result.active}
        q.append(config.q)
        dq.append(result.dq)
        errors.append([np.linalg.norm(task.error(config)) for task in tasks])
        bound.append(names)
    return np.array(q), np.array(dq), np.array(errors), bound


def assert_same(trajectory: qpik.Trajectory, loop: tuple, tolerance: float) -> None:
    q, dq, errors, bound = loop
    assert len(trajectory) == len(q)
    np.testing.assert_allclose(trajectory.q, q, rtol=0, atol=tolerance)
    np.testing.assert_allclose(trajectory.dq, dq, rtol=0, atol=tolerance)
    for index, column in trajectory.errors.items():
        np.testing.assert_allclose(column, errors[:, index], rtol=0, atol=tolerance)
    assert [set(names) for names in trajectory.active] == bound


@pytest.mark.parametrize("steps", [1, 3])
@pytest.mark.parametrize("case", sorted(CASES))
def test_track_is_the_python_loop_of_step_and_integrate(case: str, steps: int) -> None:
    config, tasks, targets, limits = CASES[case]()
    assert compiled.eligible(tasks, limits)
    start = config.q
    trajectory = qpik.track(config, tasks, targets, limits, dt=DT, steps_per_frame=steps)
    np.testing.assert_array_equal(config.q, trajectory.q[-1])
    for task, rows in targets.items():  # the targets end at the last frame's
        np.testing.assert_array_equal(task.kernel_target().reshape(rows[-1].shape), rows[-1])
    config.update(start)
    loop = python_loop(config, tasks, targets, limits, steps)
    assert_same(trajectory, loop, 1e-12)
    assert trajectory.bound.any(), "limits must bind"
    assert not trajectory.bound.all(), "and not in every frame"


def test_the_reference_path_is_the_same_loop() -> None:
    """A task the core does not take: the whole track runs in Python, to the same numbers."""
    config, tasks, targets, limits = panda_case()
    ee = PythonPose("ee")
    targets[ee] = targets.pop(tasks[0])
    tasks[0] = ee
    assert not compiled.eligible(tasks, limits)
    start = config.q
    trajectory = qpik.track(config, tasks, targets, limits, dt=DT, steps_per_frame=2)
    config.update(start)
    assert_same(trajectory, python_loop(config, tasks, targets, limits, 2), 0.0)


def test_the_core_runs_the_frames() -> None:
    config, tasks, targets, limits = panda_case()
    for task, rows in targets.items():
        task.set_target(rows[0])
    plan = compiled.plan_for(config, tasks, limits)
    assert plan is not None
    options = step_options(DT, 1e-2, "qp", "daqp", None)
    kernel = [(i, task.kernel_targets(targets[task])) for i, task in enumerate(tasks)]

    def retry(frame: int) -> list[bool]:
        raise AssertionError("no step here needs Python")

    found = compiled.compiled_track(config, tasks, limits, options, kernel, 40, 1, retry)
    assert found is not None and found["q"].shape == (40, config.model.nq)


def test_tasks_not_in_targets_keep_theirs_and_limit_names_come_once() -> None:
    config, tasks, targets, limits = panda_case()
    posture = tasks[1]
    posture.set_target(config.q)
    held = posture.kernel_target()
    del targets[posture]
    limits.append(qpik.JointVelocityLimit(config.model, 0.3))  # the same name twice
    trajectory = qpik.track(config, tasks, targets, limits, dt=DT)
    assert posture.kernel_target() is held
    assert trajectory.limit_names == ("JointPositionLimit", "JointVelocityLimit")
    assert trajectory.bound.shape == (40, 2) and trajectory.bound[:, 1].any()
    copied = pickle.loads(pickle.dumps(trajectory))
    np.testing.assert_array_equal(copied.q, trajectory.q)
    assert copied.active == trajectory.active


@pytest.mark.parametrize(
    ("change", "error", "match"),
    [
        (lambda t, ts: {qpik.PoseTask("ee"): t[ts[0]]}, qpik.InvalidParameter, "not one of"),
        (lambda t, ts: {}, qpik.InvalidParameter, "non-empty mapping"),
        (lambda t, ts: {**t, ts[1]: t[ts[1]][:-1]}, qpik.InvalidShape, "hold 39 frames"),
        (lambda t, ts: {ts[0]: t[ts[0]][:, :3]}, qpik.InvalidShape, r"row 0: target must"),
        (lambda t, ts: {ts[0]: nan_at(t[ts[0]], 7)}, qpik.NonFiniteValue, r"tasks\[0\]\), row 7"),
        (lambda t, ts: {ts[1]: nan_at(t[ts[1]], 39)}, qpik.NonFiniteValue, r"tasks\[1\]\), row 39"),
        (lambda t, ts: {ts[0]: 2 * t[ts[0]]}, qpik.InvalidTarget, "row 0"),
        (lambda t, ts: {ts[0]: "poses"}, qpik.InvalidShape, "numeric array"),
    ],
)
@pytest.mark.parametrize("python", [False, True])
def test_bad_targets_are_refused_before_anything_moves(
    change: Callable, error: type, match: str, python: bool
) -> None:
    config, tasks, targets, limits = panda_case()
    if python:
        limits = [*limits, PythonSpeeds(config.model, 1.0)]
    start = config.q
    for task in tasks:
        task.set_target(targets[task][0] if task in targets else config.q)
    held = [task.kernel_target() for task in tasks]
    with pytest.raises(error, match=match):
        qpik.track(config, tasks, change(targets, tasks), limits, dt=DT)
    np.testing.assert_array_equal(config.q, start)
    assert all(task.kernel_target() is h for task, h in zip(tasks, held, strict=True))


def nan_at(rows: np.ndarray, frame: int) -> np.ndarray:
    rows = rows.copy()
    rows[frame].flat[0] = np.nan
    return rows


@pytest.mark.parametrize(
    ("options", "match"),
    [({"steps_per_frame": 0}, "steps_per_frame must be >= 1"), ({"dt": -1.0}, "dt")],
)
def test_bad_options_are_refused(options: dict, match: str) -> None:
    config, tasks, targets, limits = panda_case()
    with pytest.raises(qpik.InvalidParameter, match=match):
        qpik.track(config, tasks, targets, limits, **{"dt": DT, **options})


def box_case() -> tuple[qpik.Configuration, np.ndarray, list]:
    """helpers.arm_in_a_box: no step has a solution, in the core or in Python."""
    model, limits, inside = arm_in_a_box()
    return qpik.Configuration(model, inside), qpik.Configuration(model).frame_pose("ee"), limits


def test_a_frame_without_a_solution_is_named_in_both_paths() -> None:
    for task in (qpik.PoseTask("ee"), PythonPose("ee")):
        config, home, limits = box_case()
        start = config.q
        with pytest.raises(qpik.NoSolutionFound, match="at frame 0"):
            qpik.track(config, [task], {task: [home, home]}, limits, dt=DT)
        np.testing.assert_array_equal(config.q, start)


def test_a_step_the_core_does_not_solve_is_the_retrys() -> None:
    """The core hands each step its DAQP fails to retry(frame), with the GIL, and goes on with
    the limits it marks."""
    config, home, limits = box_case()
    task = qpik.PoseTask("ee")
    task.set_target(home)
    assert compiled.compiled_step(config, [task], limits, DT, 1e-2) is None
    options = step_options(DT, 1e-2, "qp", "daqp", None)
    calls: list[int] = []

    def retry(frame: int) -> list[bool]:
        calls.append(frame)
        config.integrate(np.zeros(config.model.nv))
        return [False, True]

    kernel = [(0, np.array([home.ravel()] * 3))]
    found = compiled.compiled_track(config, [task], limits, options, kernel, 3, 2, retry)
    assert found is not None and calls == [0, 0, 1, 1, 2, 2]
    assert found["bound"].tolist() == [[False, True]] * 3
    np.testing.assert_array_equal(found["dq"], 0.0)


def test_a_retry_integrates_the_configuration_but_cannot_reenter_its_plan() -> None:
    """The retry runs on the thread of the track, which holds the configuration: it may
    integrate it (as qpik.track's retry does), but a call of the plan running the track would
    overwrite its buffers under it, and raises ConcurrentUse instead."""
    config, home, limits = box_case()
    task = qpik.PoseTask("ee")
    task.set_target(home)
    plan = compiled.plan_for(config, [task], limits)
    assert plan is not None
    options = step_options(DT, 1e-2, "qp", "daqp", None)
    refused: list[str] = []

    def retry(frame: int) -> list[bool]:
        config.integrate(np.zeros(config.model.nv))
        try:
            plan.core.set_target(0, home.ravel())
        except qpik.ConcurrentUse as error:
            refused.append(str(error))
        return [False, False]

    kernel = [(0, np.array([home.ravel()] * 2))]
    found = compiled.compiled_track(config, [task], limits, options, kernel, 2, 1, retry)
    assert found is not None and len(refused) == 2
    assert all("two threads at once" in message for message in refused)


def test_the_retry_is_a_python_step() -> None:
    """qpik.track's retry of a frame: that frame's targets, then step_with and integrate."""
    config, tasks, targets, limits = panda_case()
    other = copy.copy(config)
    options = step_options(DT, 1e-2, "qp", "daqp", None)
    rows = {task: np.asarray(values) for task, values in targets.items()}
    bound = _retry(config, tasks, limits, options, rows, 5)
    for task, values in rows.items():
        task.set_target(values[5])
    result = qpik.step(other, tasks, DT, limits)
    other.integrate(result.dq)
    np.testing.assert_allclose(config.q, other.q, rtol=0, atol=1e-12)
    names = {active.limit for active in result.active}
    assert bound == [limit.name in names for limit in limits]


def test_the_frames_run_without_the_gil() -> None:
    """While a long track runs in a thread, this thread keeps running Python: the longest pause
    it sees is a small part of the track's time (holding the GIL, it would be nearly all)."""
    config, tasks, targets, limits = panda_case()

    def frames(count: int) -> object:
        many = {tasks[0]: np.resize(targets[tasks[0]], (count, 4, 4))}
        return qpik.track(config, tasks, many, limits, dt=DT)

    pause, took = longest_pause(frames, 30_000)
    assert pause < 0.5 * took, f"the longest pause {pause:.3f} s of a {took:.3f} s track"


def test_ctrl_c_stops_a_track_in_the_core() -> None:
    """Ctrl-C 0.2 s into a track of a million steps (seconds of work) stops it within a few
    polls, and leaves the configuration free to track again."""
    if not compiled.AVAILABLE:
        pytest.skip("the compiled core is unavailable")
    config, tasks, targets, limits = panda_case()
    frames = 20_000
    targets = {tasks[0]: np.resize(targets[tasks[0]], (frames, 4, 4))}
    took = seconds_to_interrupt(
        lambda: qpik.track(config, tasks, targets, limits, dt=DT, steps_per_frame=50)
    )
    assert took < 1.5, f"gave way {took:.2f} s after its start"
    assert np.isfinite(config.q).all()
    short = {task: values[:3] for task, values in targets.items()}
    assert len(qpik.track(config, tasks, short, limits, dt=DT)) == 3


def random_poses(rng: np.random.Generator, count: int, scale: float = 1.0) -> np.ndarray:
    poses = np.repeat(np.eye(4)[None], count, axis=0)
    for pose in poses:
        rotation = np.empty(9)
        quaternion = rng.normal(size=4)
        mujoco.mju_quat2Mat(rotation, quaternion / np.linalg.norm(quaternion))
        pose[:3, :3] = rotation.reshape(3, 3) * scale
        pose[:3, 3] = rng.normal(size=3)
    return poses


def one_at_a_time(task: qpik.Task, rows: np.ndarray) -> np.ndarray | type:
    """The base class's kernel_targets (set_target row by row), or the error it raises."""
    try:
        return qpik.Task.kernel_targets(task, rows)
    except qpik.QpikError as error:
        return type(error)


@pytest.mark.parametrize("scale", [1.0, 1 + 4e-7, 1 + 6e-7, -1.0])  # tolerance 1e-6 on 2 eps
def test_kernel_targets_at_once_are_set_target_row_by_row(scale: float) -> None:
    """Each task that checks its targets at once gives what set_target gives row by row, and
    refuses what it refuses (a rotation just within or beyond the tolerance, a reflection)."""
    model = qpik.load_robot("panda")
    rng = np.random.default_rng(0)
    poses = random_poses(rng, 20, scale)
    points = rng.normal(size=(20, 3))
    cases = [
        (qpik.PoseTask("ee"), poses),
        (qpik.RelativePoseTask("ee", "site", "link0", "body"), poses),
        (qpik.ComTask(), points),
        (qpik.LookAtTask("ee", "site", [0.0, 0.0, 1.0]), points),
        (qpik.PostureTask(model), rng.normal(size=(20, model.nq))),
        (qpik.AxisAlignTask("ee", "site", [0.0, 0.0, 1.0]), points),  # the default
    ]
    for task, rows in cases:
        expected = one_at_a_time(task, rows)
        if isinstance(expected, type):
            with pytest.raises(expected, match="row 0: "):
                task.kernel_targets(rows)
        else:
            np.testing.assert_array_equal(task.kernel_targets(rows), expected)
    bad = points.copy()
    bad[4, 1] = np.inf
    with pytest.raises(qpik.NonFiniteValue, match="row 4: "):
        qpik.ComTask().kernel_targets(bad)
