"""Solves/s of qpik.distributed.solve_many on a local Ray cluster against qpik.solve_many on this
machine, and what Ray's start costs.

The Panda's hand sent to the poses of N random configurations, each solved as a reachability
map solves its poses (qpik.experiments.reach.SOLVE_OPTIONS: 1 mm / 1e-3 rad, 300 steps, 3
restarts, seeded). Rows: the local batch on 1 thread and on every core; the Ray cluster (one
worker per core, one thread each, its default chunks) after its start. Every row gives the same
answers (tests/test_distributed.py holds them equal); the table reports the median of the
repeats, and Ray's start (``ray.init``) and first call (its workers importing qpik) once.

    python benchmarks/ray_speed.py            # 3 repeats of 2000 solves
    python benchmarks/ray_speed.py --quick    # 1 repeat of 200 solves
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import ray
from _common import add_out_option, machine, median, written

import qpik
from qpik.experiments.reach import SOLVE_OPTIONS


def problem(count: int) -> tuple[qpik.Configuration, qpik.PoseTask, list, np.ndarray]:
    """The Panda, its hand's pose task, its joint limits and ``count`` reachable targets."""
    model = qpik.load_robot("panda")
    rng = np.random.default_rng(0)
    probe = qpik.Configuration(model)
    targets = []
    for _ in range(count):
        probe.update(rng.uniform(*model.jnt_range.T))
        targets.append(probe.frame_pose("ee"))
    task = qpik.PoseTask("ee", "site")
    return qpik.Configuration(model), task, [qpik.JointPositionLimit(model)], np.array(targets)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 repeat of 200 solves")
    add_out_option(parser)
    args = parser.parse_args()
    repeats, count = (1, 200) if args.quick else (3, 2000)
    cores = os.cpu_count() or 1
    config, task, limits, targets = problem(count)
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
        say(f"Panda, {count} solves, medians of {repeats} runs; {machine()}")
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
