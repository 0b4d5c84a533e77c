"""solve_many(): N solves in one call, identical to N calls of qpik.solve, checked up front."""

from __future__ import annotations

import copy
from typing import Any

import mujoco
import numpy as np
import pytest
from helpers import longest_pause, seconds_to_interrupt

import qpik
from qpik.solve import random_configuration

# Few steps and restarts: some solves converge at once, some restart, some run out of steps.
OPTIONS = {"tol": 1e-6, "max_iters": 40, "restarts": 3}


def reachable(model: mujoco.MjModel, count: int, seed: int = 0) -> np.ndarray:
    """``(count, 4, 4)`` poses of site "ee" at random configurations within the ranges."""
    config = qpik.Configuration(model)
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(count):
        config.update(random_configuration(model, rng))
        poses.append(config.frame_pose("ee", "site"))
    return np.array(poses)


def loop(
    config: qpik.Configuration,
    tasks: list[qpik.Task],
    targets: dict[qpik.Task, np.ndarray],
    limits: list[qpik.Limit],
    starts: np.ndarray,
    seeds: np.ndarray,
    **options: object,
) -> list[qpik.SolveResult]:
    """The N calls of qpik.solve that solve_many stands for, each on a fresh configuration."""
    found = []
    for i in range(len(starts)):
        for task, values in targets.items():
            task.set_target(values[i])
        found.append(
            qpik.solve(
                qpik.Configuration(config.model, starts[i]),
                tasks,
                limits,
                seed=int(seeds[i]),
                **options,  # type: ignore[arg-type]
            )
        )
    return found


def panda_batch(
    panda: mujoco.MjModel, count: int = 24
) -> tuple[qpik.Configuration, qpik.PoseTask, np.ndarray, list[qpik.Limit], np.ndarray]:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee", "site")
    rng = np.random.default_rng(1)
    starts = np.array([random_configuration(panda, rng) for _ in range(count)])
    return config, task, reachable(panda, count), [qpik.JointPositionLimit(panda)], starts


def compiled_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the Python loop of solve_many fail: the batch must run in the core."""
    if qpik.compiled.AVAILABLE:
        monkeypatch.setattr(qpik.batch, "_loop", None)


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_identical_to_the_loop_of_solve(
    panda: mujoco.MjModel, threads: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    compiled_only(monkeypatch)
    config, task, poses, limits, starts = panda_batch(panda)
    # Seeds of 1 to 4 words of 32 bits and beyond 2**128.
    seeds = np.array([i * 2 ** (32 * (i % 5)) + 7 for i in range(len(poses))], dtype=object)
    batch = qpik.solve_many(
        config,
        [task],
        {task: poses},
        limits,
        starts=starts,
        seeds=seeds,
        threads=threads,
        **OPTIONS,
    )
    expected = loop(config, [task], {task: poses}, limits, starts, seeds, **OPTIONS)
    assert len(batch) == len(poses)
    assert np.array_equal(batch.q, [r.q for r in expected])
    assert batch.converged.tolist() == [r.converged for r in expected]
    assert batch.iterations.tolist() == [r.iterations for r in expected]
    assert np.array_equal(batch.position_error, [r.error_history[-1, 0] for r in expected])
    assert np.array_equal(batch.orientation_error, [r.error_history[-1, 1] for r in expected])
    assert np.all(batch.time > 0)
    # The batch is the mix it is meant to be: first attempts, restarts, and failures.
    attempts = [r.attempts for r in expected]
    assert min(attempts) == 1 and max(attempts) > 1
    assert batch.converged.any() and not batch.converged.all()


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_identical_where_steps_fail_and_are_retried(
    threads: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Starts inside a box the collision rows push out of and the ranges bar: the core's step
    fails, its retry in Python (GIL taken back) finds no solution either, the attempt fails and
    restarts draw (GIL taken back) from each solve's own generator."""
    compiled_only(monkeypatch)
    panda_xml = (qpik.robots.ROBOTS_DIR / "panda.xml").read_text()
    box = '<geom name="box" type="box" size="0.1 0.1 0.1" pos="0.5 0 0.3"/>'
    model = mujoco.MjModel.from_xml_string(panda_xml.replace("<worldbody>", f"<worldbody>{box}", 1))
    limits: list[qpik.Limit] = [
        qpik.JointPositionLimit(model),
        qpik.CollisionAvoidanceLimit(model, [(["link5", "link6", "link7", "hand"], ["box"])]),
    ]
    inside = np.array([1.764, -1.76, -1.556, -2.272, -0.374, 2.031, -2.897])
    config = qpik.Configuration(model)
    task = qpik.PoseTask("ee")
    poses = np.repeat([config.frame_pose("ee")], 6, axis=0)
    starts = np.array([inside, config.q] * 3)
    seeds = np.array([0, 1, 2, 0, 5, 6])
    options = {"restarts": 5, "max_iters": 200}
    batch = qpik.solve_many(
        config, [task], {task: poses}, limits, starts=starts, seeds=seeds, threads=threads,
        **options,
    )  # fmt: skip
    expected = loop(config, [task], {task: poses}, limits, starts, seeds, **options)
    assert min(r.failed_attempts for r in expected[::2]) >= 1
    assert np.array_equal(batch.q, [r.q for r in expected])
    assert batch.iterations.tolist() == [r.iterations for r in expected]
    assert batch.converged.tolist() == [r.converged for r in expected]


def test_the_batch_releases_the_gil(panda: mujoco.MjModel) -> None:
    """While a batch runs in the core, another Python thread runs: the longest it waits is a
    small part of the batch's time (held, it would wait for the whole batch)."""
    if not qpik.compiled.AVAILABLE:
        pytest.skip("the compiled core is unavailable")
    config, task, poses, limits, starts = panda_batch(panda, 480)
    long: dict[str, Any] = {"threads": 1, "tol": 1e-9, "max_iters": 300, "restarts": 0}

    def batch(count: int) -> object:  # no restarts: no call back into Python
        many = {task: np.resize(poses, (count, 4, 4))}
        begin = np.resize(starts, (count, starts.shape[1]))
        seeds = range(count)
        return qpik.solve_many(config, [task], many, limits, starts=begin, seeds=seeds, **long)

    pause, took = longest_pause(batch, 480)
    assert pause < 0.5 * took, f"the longest pause {pause:.3f} s of a {took:.3f} s batch"


def test_ctrl_c_stops_every_thread_of_a_batch(panda: mujoco.MjModel) -> None:
    """Ctrl-C 0.2 s into a batch of seconds (8000 unreachable targets, 300 steps each, on two
    threads) stops it within a few polls."""
    if not qpik.compiled.AVAILABLE:
        pytest.skip("the compiled core is unavailable")
    config, task, _, limits, _ = panda_batch(panda, 1)
    far = np.repeat(np.eye(4)[None], 8000, axis=0)
    far[:, :3, 3] = [5.0, 0.0, 0.0]
    options: dict[str, Any] = {"threads": 2, "max_iters": 300, "restarts": 0}
    took = seconds_to_interrupt(
        lambda: qpik.solve_many(config, [task], {task: far}, limits, **options)
    )
    assert took < 1.5, f"gave way {took:.2f} s after its start"


def test_without_seeds_each_solve_draws_fresh_entropy(panda: mujoco.MjModel) -> None:
    """seeds=None is seed=None in each solve: restarts of the same problem go different ways."""
    config, task, poses, limits, starts = panda_batch(panda)
    seeds = np.arange(len(poses)) + 7
    expected = loop(config, [task], {task: poses}, limits, starts, seeds, **OPTIONS)
    restarted = next(i for i, r in enumerate(expected) if r.attempts > 1 and r.iterations)
    same = {task: np.repeat(poses[[restarted]], 6, axis=0)}
    batch = qpik.solve_many(
        config, [task], same, limits, starts=np.repeat(starts[[restarted]], 6, axis=0), **OPTIONS
    )
    assert len(np.unique(batch.q, axis=0)) > 1


def test_the_python_path_too(panda: mujoco.MjModel) -> None:
    """Outside the compiled path (method "dls") it is the same loop."""
    config, task, poses, limits, starts = panda_batch(panda, 4)
    seeds = np.arange(4)
    options = {**OPTIONS, "method": "dls"}
    batch = qpik.solve_many(
        config, [task], {task: poses}, limits, starts=starts, seeds=seeds, **options
    )
    expected = loop(config, [task], {task: poses}, limits, starts, seeds, **options)
    assert np.array_equal(batch.q, [r.q for r in expected])


def test_several_tasks_and_the_defaults(panda: mujoco.MjModel) -> None:
    """Postures and poses per solve; without starts every solve starts at config.q, and tasks
    left out of targets keep their own target."""
    config, task, poses, limits, _ = panda_batch(panda, 6)
    posture, damping = qpik.PostureTask(panda, cost=1e-3), qpik.DampingTask(panda, cost=1e-4)
    rng = np.random.default_rng(2)
    postures = np.array([random_configuration(panda, rng) for _ in range(6)])
    tasks: list[qpik.Task] = [task, posture, damping]
    targets = {task: poses, posture: postures}
    batch = qpik.solve_many(config, tasks, targets, limits, seeds=range(6), **OPTIONS)
    starts = np.tile(config.q, (6, 1))
    expected = loop(config, tasks, targets, limits, starts, np.arange(6), **OPTIONS)
    assert np.array_equal(batch.q, [r.q for r in expected])


def test_leaves_the_configuration_and_tasks_alone(panda: mujoco.MjModel) -> None:
    config, task, poses, limits, starts = panda_batch(panda, 3)
    task.set_target(poses[0])
    before_q, before_target = config.q, task.transform_target_to_world
    qpik.solve_many(config, [task], {task: poses[1:]}, limits, starts=starts[1:], **OPTIONS)
    assert np.array_equal(config.q, before_q)
    assert task.transform_target_to_world is before_target


def test_no_solves(panda: mujoco.MjModel) -> None:
    config, task, _, limits, _ = panda_batch(panda, 1)
    batch = qpik.solve_many(config, [task], {task: np.empty((0, 4, 4))}, limits)
    assert len(batch) == 0 and batch.q.shape == (0, panda.nq)


def test_bad_input_raises_before_any_solve(panda: mujoco.MjModel) -> None:
    config, task, poses, limits, starts = panda_batch(panda, 4)
    other = qpik.PoseTask("ee", "site")
    damping = qpik.DampingTask(panda, cost=1e-4)
    bad = poses.copy()
    bad[2, 0, 3] = np.nan
    cases: list[tuple[dict[str, object], type[Exception], str]] = [
        ({"targets": {other: poses}}, qpik.InvalidParameter, "not one of tasks"),
        ({"targets": {task: bad}}, qpik.NonFiniteValue, r"target 2 of tasks\[0\]"),
        ({"targets": {task: poses[:, :3]}}, qpik.InvalidShape, r"target 0 of tasks\[0\]"),
        ({"starts": starts[:3]}, qpik.InvalidShape, "starts must hold 4"),
        ({"starts": starts[:, :3]}, qpik.InvalidShape, r"starts must have shape \(4, 7\)"),
        ({"seeds": [0, 1, 2]}, qpik.InvalidShape, "seeds must hold 4"),
        ({"seeds": [0, 1, -2, 3]}, qpik.InvalidParameter, r"seeds\[2\]: seed must be"),
        ({"threads": 0}, qpik.InvalidParameter, "threads must be"),
        ({"seed": 3}, qpik.InvalidParameter, "give seeds="),
        ({"tol": -1.0}, qpik.InvalidParameter, "position_tol must be > 0"),
        ({"targets": [poses]}, qpik.InvalidParameter, "targets must be a mapping"),
        ({"targets": {}}, qpik.InvalidParameter, "needs N"),
        ({"targets": {damping: poses}}, qpik.InvalidParameter, "takes no target"),
    ]
    for changes, error, message in cases:
        arguments: dict[str, object] = {"targets": {task: poses}, **changes}
        targets = arguments.pop("targets")
        copied = copy.copy(task)
        with pytest.raises(error, match=message):
            qpik.solve_many(config, [task, damping], targets, limits, **arguments)  # type: ignore[arg-type]
        assert task.transform_target_to_world is copied.transform_target_to_world
