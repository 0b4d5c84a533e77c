"""Solves/s of qpik.distributed.solve_many on a local Ray cluster against qpik.solve_many on this
machine, and what Ray's start costs.

The poses of a reachability map of the Panda's hand (qpik.experiments.reach.plan_map: every
voxel within reach in every orientation, reachable or not), solved as the map solves them
(reach.SOLVE_OPTIONS: 1 mm / 1e-3 rad, 300 steps, 3 restarts, seeded). Rows: the local batch on
1 thread and on every core; the Ray cluster (one worker per core, one thread each, its default
chunks) after its start. Every row gives the same answers (tests/test_distributed.py holds them
equal); the table reports the median of the repeats, and Ray's start (``ray.init``) and first
call (its workers importing qpik) once.

    python benchmarks/ray_speed.py            # 3 repeats, grid 0.2 m, 8 orientations
    python benchmarks/ray_speed.py --quick    # 1 repeat, grid 0.3 m, 4 orientations
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import numpy as np
import ray
from _common import add_out_option, machine, median, written

import qpik
from qpik.experiments.reach import SOLVE_OPTIONS, plan_map


def problem(grid: float, orientations: int) -> tuple[qpik.Configuration, Any, list, np.ndarray]:
    """The Panda, its hand's pose task, its joint limits and the map's poses."""
    plan = plan_map("panda", "ee", grid=grid, orientations=orientations)
    task = qpik.PoseTask("ee", "site")
    model = plan.model
    return qpik.Configuration(model), task, [qpik.JointPositionLimit(model)], plan.targets


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 repeat of 200 solves")
    add_out_option(parser)
    args = parser.parse_args()
    repeats, grid, orientations = (1, 0.3, 4) if args.quick else (3, 0.2, 8)
    cores = os.cpu_count() or 1
    config, task, limits, targets = problem(grid, orientations)
    count = len(targets)
    seeds = np.arange(count)

    def local(threads: int) -> float:
        start = time.perf_counter()
        qpik.solve_many(
            config, [task], {task: targets}, limits, seeds=seeds, threads=threads, **SOLVE_OPTIONS
        )
        return time.perf_counter() - start

    def on_ray() -> float:
        start = time.perf_counter()
        qpik.distributed.solve_many(
            config, [task], {task: targets}, limits, seeds=seeds, **SOLVE_OPTIONS
        ).result()
        return time.perf_counter() - start

    started = time.perf_counter()
    ray.init(num_cpus=cores, include_dashboard=False, log_to_driver=False)
    start_time = time.perf_counter() - started
    first_call = on_ray()
    runs = {"local, 1 thread": lambda: local(1), f"local, {cores} threads": lambda: local(cores)}
    runs[f"Ray, local cluster of {cores} CPUs"] = on_ray
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            times[name].append(run())
    ray.shutdown()
    one = median(times["local, 1 thread"])
    with written(__file__, args.out, full=not args.quick) as say:
        say(
            f"Panda map, grid {grid} m, {orientations} orientations: {count} solves, medians of "
            f"{repeats} runs; {machine()}"
        )
        say()
        say("| run | seconds | solves/s | speed-up over 1 thread |")
        say("|---|---:|---:|---:|")
        for name, values in times.items():
            seconds = median(values)
            say(f"| {name} | {seconds:.2f} | {count / seconds:,.0f} | {one / seconds:.2f} |")
        say()
        say(f"Ray's start (ray.init): {start_time:.1f} s; its first call: {first_call:.1f} s.")


if __name__ == "__main__":
    main()
