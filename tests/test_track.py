"""qpik.track: the frame loop in the core against the Python loop of set_target, step and
integrate, its Trajectory, and its checks of the targets."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pytest

import qpik
from qpik import compiled
from qpik.step import step_options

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


def test_a_frame_without_a_solution_is_named_in_both_paths() -> None:
    """The arm inside a box that its collision rows ask it to leave while its ranges bar it
    (test_solve): the core's DAQP fails, the Python step too, and track names the frame."""
    panda_xml = (qpik.robots.ROBOTS_DIR / "panda.xml").read_text()
    box = '<geom name="box" type="box" size="0.1 0.1 0.1" pos="0.5 0 0.3"/>'
    model = mujoco.MjModel.from_xml_string(panda_xml.replace("<worldbody>", f"<worldbody>{box}", 1))
    limits = [
        qpik.JointPositionLimit(model),
        qpik.CollisionAvoidanceLimit(model, [(["link5", "link6", "link7", "hand"], ["box"])]),
    ]
    inside = np.array([1.764, -1.76, -1.556, -2.272, -0.374, 2.031, -2.897])
    home = qpik.Configuration(model).frame_pose("ee")
    for task in (qpik.PoseTask("ee"), PythonPose("ee")):
        config = qpik.Configuration(model, inside)
        with pytest.raises(qpik.NoSolutionFound, match="at frame 0"):
            qpik.track(config, [task], {task: [home, home]}, limits, dt=DT)
