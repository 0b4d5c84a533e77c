"""Batch solve throughput: qpik.solve_many on 1 and 2 threads against the loop of qpik.solve.

The TRAC-IK protocol of benchmarks/solve_rate.py (random configurations within the joint
limits, their poses of site "ee" as targets, the mid-range configuration as start, tolerance
1e-5, a 5 ms budget per target, seed i for target i), run three ways on the same targets:

* Python loop: ``set_target`` and ``qpik.solve`` per target, as solve_rate.py runs it;
* ``qpik.solve_many(..., threads=1)`` and ``threads=2``: the whole batch in the core.

Solves per second over the batch, median over rounds taken in turns so that the machine's load
falls on all alike; "solved" is the share converged, over all rounds. The thread speed-up is
judged against a calibration load: SHA-256 over 64 KiB buffers (pure CPU in C, with the GIL
released, no memory traffic beyond the cache) on 1 and 2 Python threads, in the same rounds: its
2-thread speed-up is what this machine gives two threads of CPU work (below 2 where other
processes share the cores), and the batch's own is given as a share of it.

    python benchmarks/batch_speed.py             # 2000 targets per robot, 5 rounds
    python benchmarks/batch_speed.py --quick     # 40 targets per robot, 1 round
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import threading
import time
from collections.abc import Callable

import numpy as np
from _common import add_out_option, machine, progress, written

import qpik
from qpik.solve import random_configuration

TOL = 1e-5
BUDGET = 5e-3
ROBOTS = ("panda", "ur5e")
CHUNK = bytes(range(256)) * 256  # 64 KiB
"""One buffer of the calibration load."""


def targets(model: object, count: int) -> np.ndarray:
    """solve_rate.py's targets: the poses of site "ee" at random configurations (rng 0)."""
    check = qpik.Configuration(model)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    poses = []
    for _ in range(count):
        check.update(random_configuration(check.model, rng))
        poses.append(check.frame_pose("ee", "site"))
    return np.array(poses)


def calibration(threads: int, hashes: int) -> float:
    """Wall time [s] of ``threads`` Python threads, each hashing ``hashes`` buffers."""

    def work() -> None:
        for _ in range(hashes):
            hashlib.sha256(CHUNK).digest()

    workers = [threading.Thread(target=work) for _ in range(threads)]
    start = time.perf_counter()
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    return time.perf_counter() - start


def runs(name: str, count: int) -> dict[str, Callable[[], tuple[float, int]]]:
    """Each way to solve the batch: a call giving (wall time [s], solves converged)."""
    model = qpik.load_robot(name)
    poses = targets(model, count)
    start = model.jnt_range.mean(axis=1)
    config = qpik.Configuration(model, start)
    task = qpik.PoseTask("ee", "site")
    limits = [qpik.JointPositionLimit(model)]

    def loop() -> tuple[float, int]:
        solved = 0
        begin = time.perf_counter()
        for index, pose in enumerate(poses):
            config.update(start)
            task.set_target(pose)
            solved += qpik.solve(
                config, [task], limits=limits, tol=TOL, max_time=BUDGET, seed=index
            ).converged
        return time.perf_counter() - begin, solved

    def batch(threads: int) -> Callable[[], tuple[float, int]]:
        def run() -> tuple[float, int]:
            config.update(start)
            begin = time.perf_counter()
            found = qpik.solve_many(
                config, [task], {task: poses}, limits, seeds=np.arange(count), threads=threads,
                tol=TOL, max_time=BUDGET,
            )  # fmt: skip
            return time.perf_counter() - begin, int(found.converged.sum())

        return run

    return {
        "Python loop of qpik.solve": loop,
        "solve_many, threads=1": batch(1),
        "solve_many, threads=2": batch(2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="40 targets per robot, 1 round")
    add_out_option(parser)
    args = parser.parse_args()
    count, rounds = (40, 1) if args.quick else (2000, 5)
    hashes = 200 if args.quick else 1500
    with written(__file__, args.out, full=not args.quick) as say:
        say(
            f"{count} random reachable targets per robot, tol {TOL:g}, budget "
            f"{BUDGET * 1e3:g} ms, median of {rounds} round{'s' * (rounds > 1)}; {machine()}"
        )
        say()
        say(
            "| robot | run | solves/s | × Python loop | 2-thread speed-up | × calibration's "
            "| solved |"
        )
        say("|---|---|---:|---:|---:|---:|---:|")
        for name in ROBOTS:
            ways = runs(name, count)
            speeds: dict[str, list[float]] = {label: [] for label in ways}
            solved = dict.fromkeys(ways, 0)
            scaling, calibrated = [], []
            for done in range(rounds):
                times = {}
                for label, run in ways.items():
                    times[label], converged = run()
                    speeds[label].append(count / times[label])
                    solved[label] += converged
                scaling.append(times["solve_many, threads=1"] / times["solve_many, threads=2"])
                calibrated.append(2 * calibration(1, hashes) / calibration(2, hashes))
                progress(name, done + 1, rounds)
            loop = statistics.median(speeds["Python loop of qpik.solve"])
            reference = statistics.median(calibrated)
            for label, values in speeds.items():
                speed = statistics.median(values)
                threads = label.endswith("threads=2")
                speedup = statistics.median(scaling)
                say(
                    f"| {name} | {label} | {speed:.0f} | {speed / loop:.2f} | "
                    f"{f'{speedup:.2f}' if threads else ''} | "
                    f"{f'{speedup / reference:.2f}' if threads else ''} | "
                    f"{solved[label] / (count * rounds) * 100:.2f} % |"
                )
            say(f"| {name} | calibration: SHA-256 on 2 threads | | | {reference:.2f} | 1.00 | |")


if __name__ == "__main__":
    main()
