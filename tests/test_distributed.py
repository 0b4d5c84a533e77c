"""qpik.distributed on a local Ray cluster of 2 CPUs: the rows of the local batch, in input
order, whatever the chunks; a failed chunk reported by number with its error, the others kept;
Ray imported only when asked for."""

from __future__ import annotations

import copy
import dataclasses
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import qpik
from qpik import distributed
from qpik.experiments.cli import main

ray = pytest.importorskip("ray")

SOLVE = {"max_iters": 100, "restarts": 2, "tol": 1e-4}
"""Short solves: the check is identity with the local batch, not the solve rate."""


@pytest.fixture(scope="module")
def cluster() -> Iterator[None]:
    """One local cluster of 2 CPUs for the module (its start takes ~10 s on this machine)."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # for Exploding
    yield
    ray.shutdown()


def panda_problem(count: int) -> tuple[qpik.Configuration, qpik.PoseTask, list[Any], np.ndarray]:
    """The Panda, a pose task, its joint limits, and ``count`` reachable targets (the poses of
    random configurations)."""
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    rng = np.random.default_rng(3)
    probe = qpik.Configuration(model)
    targets = []
    for _ in range(count):
        probe.update(rng.uniform(*model.jnt_range.T))
        targets.append(probe.frame_pose("ee"))
    return config, qpik.PoseTask("ee", "site"), [qpik.JointPositionLimit(model)], np.array(targets)


def assert_same_rows(found: Any, expected: Any) -> None:
    """Every field of two batch solutions equal, but the wall times."""
    for field in dataclasses.fields(expected):
        if field.name != "time":
            name = field.name
            np.testing.assert_array_equal(getattr(found, name), getattr(expected, name), name)


@pytest.mark.usefixtures("cluster")
@pytest.mark.parametrize("chunk_size", [None, 3, 7])
def test_distributed_solve_many_gives_the_local_rows_in_input_order(chunk_size: int) -> None:
    config, task, limits, targets = panda_problem(14)
    seeds = np.arange(14) + 100
    start = config.q
    local = qpik.solve_many(config, [task], {task: targets}, limits, seeds=seeds, **SOLVE)
    found = distributed.solve_many(
        config, [task], {task: targets}, limits, seeds=seeds, chunk_size=chunk_size, **SOLVE
    )
    assert found.failures == ()
    np.testing.assert_array_equal(found.indices, np.arange(14))
    assert_same_rows(found.result(), local)
    assert local.converged.sum() >= 10  # a check of identity among mostly converged solves
    np.testing.assert_array_equal(config.q, start)


class Exploding(qpik.PoseTask):
    """A pose task that raises once its target lies beyond x = 5 m: a failure that the checks
    before the solves let through, met in a worker (this module travels to the workers by
    value)."""

    def goal_error(self, config: qpik.Configuration) -> tuple[float, float]:
        target = self.transform_target_to_world
        if target is not None and target[0, 3] > 5.0:
            raise RuntimeError(f"target at x = {target[0, 3]} m")
        return super().goal_error(config)


@pytest.mark.usefixtures("cluster")
def test_a_failed_chunk_is_reported_by_number_and_the_others_kept() -> None:
    config, _, limits, targets = panda_problem(9)
    task = Exploding("ee", "site")
    targets[4, 0, 3] = 6.0
    found = distributed.solve_many(
        config, [task], {task: targets}, limits, seeds=np.arange(9), chunk_size=3, **SOLVE
    )
    (failure,) = found.failures
    assert failure.chunk == 1
    np.testing.assert_array_equal(failure.indices, [3, 4, 5])
    assert failure.error == "RuntimeError: target at x = 6.0 m"
    kept = [0, 1, 2, 6, 7, 8]
    np.testing.assert_array_equal(found.indices, kept)
    local = qpik.solve_many(
        config, [task], {task: targets[kept]}, limits, seeds=np.arange(9)[kept], **SOLVE
    )
    assert_same_rows(found.solution, local)
    with pytest.raises(qpik.ChunkFailed, match=r"chunk 1 \(items 3 to 5\): RuntimeError"):
        found.result()


@pytest.mark.usefixtures("cluster")
def test_bad_arguments_are_refused_before_any_chunk_runs() -> None:
    """By the local batch's checks, with its errors."""
    config, task, limits, targets = panda_problem(4)
    other = qpik.PoseTask("ee", "site")
    with pytest.raises(qpik.InvalidParameter, match="not one of tasks"):
        distributed.solve_many(config, [task], {other: targets}, limits)
    with pytest.raises(qpik.InvalidShape, match="seeds must hold 4 entries"):
        distributed.solve_many(config, [task], {task: targets}, limits, seeds=[1, 2])
    with pytest.raises(qpik.InvalidParameter, match="threads_per_worker"):
        distributed.solve_many(config, [task], {task: targets}, limits, threads=2)
    with pytest.raises(qpik.InvalidParameter, match="chunk_size must be >= 1"):
        distributed.solve_many(config, [task], {task: targets}, limits, chunk_size=0)
    targets[2, 0, 3] = np.nan
    with pytest.raises(qpik.NonFiniteValue, match="target 2 of tasks"):
        distributed.solve_many(config, [task], {task: targets}, limits)


def test_missing_ray_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    config, task, limits, targets = panda_problem(2)
    with pytest.raises(qpik.MissingDependency, match=r"qpik\[ray\]"):
        distributed.solve_many(config, [task], {task: targets}, limits)


def test_import_qpik_does_not_import_ray() -> None:
    script = "import sys, qpik, qpik.distributed; print('ray' in sys.modules)"
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "False"


def clips(config: qpik.Configuration, count: int, frames: int) -> list[np.ndarray]:
    """``count`` clips of ``frames`` poses each: the hand's home pose sliding to a point a few
    centimetres away, in a different direction per clip."""
    home = config.frame_pose("ee")
    found = []
    for clip in range(count):
        direction = np.array([np.cos(clip), np.sin(clip), 0.5 * (-1) ** clip])
        poses = np.tile(home, (frames, 1, 1))
        poses[:, :3, 3] += 0.1 * np.linspace(0, 1, frames)[:, None] * direction
        found.append(poses)
    return found


@pytest.mark.usefixtures("cluster")
def test_distributed_track_many_gives_each_local_track_in_input_order() -> None:
    config, task, limits, _ = panda_problem(0)
    posture = qpik.PostureTask(config.model, cost=1e-2)
    posture.set_target(config.q)
    tasks = [task, posture]
    poses = clips(config, 5, 12)
    start = config.q
    found = distributed.track_many(
        config, tasks, [{task: clip} for clip in poses], limits, dt=0.01, chunk_size=2
    )
    assert found.failures == ()
    np.testing.assert_array_equal(found.indices, np.arange(5))
    np.testing.assert_array_equal(config.q, start)
    for clip, trajectory in zip(poses, found.result(), strict=True):
        local_config, (local_task, local_posture), local_limits = copy.deepcopy(
            (config, tasks, limits)
        )
        local = qpik.track(
            local_config, [local_task, local_posture], {local_task: clip}, local_limits, dt=0.01
        )
        np.testing.assert_array_equal(trajectory.q, local.q)
        np.testing.assert_array_equal(trajectory.bound, local.bound)
        for index, errors in local.errors.items():
            np.testing.assert_array_equal(trajectory.errors[index], errors)
    assert not np.allclose(found.trajectories[0].q, found.trajectories[1].q)  # clips differ


def test_track_many_checks_the_step_options_before_any_chunk_runs() -> None:
    config, task, limits, _ = panda_problem(0)
    clip = [{task: clips(config, 1, 3)[0]}]
    with pytest.raises(qpik.InvalidParameter, match="dt must be > 0"):
        distributed.track_many(config, [task], clip, limits, dt=-0.01)
    with pytest.raises(qpik.InvalidParameter, match="method must be one of"):
        distributed.track_many(config, [task], clip, limits, dt=0.01, method="newton")
    with pytest.raises(TypeError, match="'tol'"):
        distributed.track_many(config, [task], clip, limits, dt=0.01, tol=1e-3)


@pytest.mark.usefixtures("cluster")
def test_a_reachability_map_on_ray_is_the_local_map() -> None:
    local = qpik.reachability_map("panda", "ee", grid=0.4, orientations=2)
    on_ray = qpik.reachability_map("panda", "ee", grid=0.4, orientations=2, ray=True)
    assert local.index.max() > 0
    np.testing.assert_array_equal(on_ray.reached, local.reached)


@pytest.mark.usefixtures("cluster")
def test_qpik_reach_on_ray(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "map.npz"
    arguments = ["planar_2link", "--frame", "ee", "--grid", "1", "--orientations", "0", "--ray"]
    assert main(["reach", *arguments, "--out", str(out)]) == 0, capsys.readouterr().err
    local = qpik.reachability_map("planar_2link", "ee", grid=1.0, orientations=0)
    np.testing.assert_array_equal(qpik.ReachMap.load(out).reached, local.reached)
