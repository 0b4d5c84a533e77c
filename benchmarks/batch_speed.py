"""Batch solve throughput: qpik.solve_many on 1 and 2 threads against the loop of qpik.solve.

The TRAC-IK protocol of benchmarks/solve_rate.py (random configurations within the joint
limits, their poses of site "ee" as targets, the mid-range configuration as start, tolerance
1e-5, a 5 ms budget per target, seed i for target i), and the same with a budget of 300 steps
and 10 restarts instead (no deadline: every way gives the same answers, so the same share
solved), run three ways on the same targets:

* Python loop: ``set_target`` and ``qpik.solve`` per target, as solve_rate.py runs it;
* ``qpik.solve_many(..., threads=1)`` and ``threads=2``: the whole batch in the core.

Solves per second over the batch, median over rounds taken in turns so that the machine's load
falls on all alike; "solved" is the share converged, over all rounds. The thread speed-up is
judged against a calibration load: SHA-256 over 64 KiB buffers (pure CPU in C, with the GIL
released, no memory traffic beyond the cache) on 1 and 2 Python threads, in the same rounds: its
2-thread speed-up is what this machine gives two threads of CPU work (below 2 where other
processes share the cores), and the batch's own is given as a share of it. Hashing runs from a
few kB of registers and cache; the solves do not, and on a virtual machine two solving cores
can give less than two hashing ones. So the rounds also run the batch in two processes of their
own (``threads=1`` in each, alone and both at once): no GIL and nothing shared, the most two
cores give this very work, and the 2-thread speed-up is also given as a share of theirs.

    python benchmarks/batch_speed.py             # 2000 targets per robot, 5 rounds
    python benchmarks/batch_speed.py --quick     # 40 targets per robot, 1 round
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import multiprocessing
import statistics
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from multiprocessing.connection import Connection

import numpy as np
from _common import add_out_option, machine, progress, written

import qpik
from qpik.solve import random_configuration

TOL = 1e-5
BUDGETS: dict[str, dict[str, float]] = {
    "5 ms": {"max_time": 5e-3},
    "300 steps": {"max_iters": 300, "restarts": 10},
}
"""The protocol's wall-time budget, and a budget of steps, whose answers are repeatable."""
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


def runs(
    name: str, count: int, budget: dict[str, float]
) -> dict[str, Callable[[], tuple[float, int]]]:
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
                config, [task], limits=limits, tol=TOL, seed=index, **budget
            ).converged
        return time.perf_counter() - begin, solved

    def batch(threads: int) -> Callable[[], tuple[float, int]]:
        def run() -> tuple[float, int]:
            config.update(start)
            begin = time.perf_counter()
            found = qpik.solve_many(
                config, [task], {task: poses}, limits, seeds=np.arange(count), threads=threads,
                tol=TOL, **budget,
            )  # fmt: skip
            return time.perf_counter() - begin, int(found.converged.sum())

        return run

    return {
        "Python loop of qpik.solve": loop,
        "solve_many, threads=1": batch(1),
        "solve_many, threads=2": batch(2),
    }


def solver(connection: Connection) -> None:
    """A process of its own: for each (robot, budget, count) it is sent, the wall time [s] of
    one ``solve_many`` on 1 thread of that batch (built on first use); None ends it."""
    batches: dict[tuple[str, str, int], Callable[[], tuple[float, int]]] = {}
    while (key := connection.recv()) is not None:
        if key not in batches:
            name, budget, count = key
            batches[key] = runs(name, count, BUDGETS[budget])["solve_many, threads=1"]
        connection.send(batches[key]()[0])


@contextmanager
def two_processes() -> Iterator[list[Connection]]:
    """Two solver processes, started fresh (spawned: nothing of this one's state), each
    reached through its end of a pipe."""
    context = multiprocessing.get_context("spawn")
    ends, workers = [], []
    for _ in range(2):
        ours, theirs = context.Pipe()
        worker = context.Process(target=solver, args=(theirs,), daemon=True)
        worker.start()
        ends.append(ours)
        workers.append(worker)
    try:
        yield ends
    finally:
        for end in ends:
            end.send(None)
        for worker in workers:
            worker.join()


def in_processes(ends: list[Connection], key: tuple[str, str, int]) -> float:
    """The batch solved in each of the processes at once: the longest of their times [s]."""
    for end in ends:
        end.send(key)
    return max(end.recv() for end in ends)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="40 targets per robot, 1 round")
    add_out_option(parser)
    args = parser.parse_args()
    count, rounds = (40, 1) if args.quick else (2000, 5)
    hashes = 200 if args.quick else 1500
    with written(__file__, args.out, full=not args.quick) as say, two_processes() as ends:
        say(
            f"{count} random reachable targets per robot, tol {TOL:g}, median of {rounds} "
            f"round{'s' * (rounds > 1)}; {machine()}"
        )
        say()
        say(
            "| robot | budget | run | solves/s | × Python loop | 2-way speed-up "
            "| × calibration's | × 2 processes' | solved |"
        )
        say("|---|---|---|---:|---:|---:|---:|---:|---:|")
        for name, (budget, options) in itertools.product(ROBOTS, BUDGETS.items()):
            ways = runs(name, count, options)
            speeds: dict[str, list[float]] = {label: [] for label in ways}
            solved = dict.fromkeys(ways, 0)
            scaling, calibrated, apart, both = [], [], [], []
            for done in range(rounds):
                times = {}
                for label, run in ways.items():
                    times[label], converged = run()
                    speeds[label].append(count / times[label])
                    solved[label] += converged
                scaling.append(times["solve_many, threads=1"] / times["solve_many, threads=2"])
                calibrated.append(2 * calibration(1, hashes) / calibration(2, hashes))
                alone = in_processes(ends[:1], (name, budget, count))
                together = in_processes(ends, (name, budget, count))
                apart.append(2 * alone / together)
                both.append(2 * count / together)
                progress(f"{name}, {budget}", done + 1, rounds)
            loop = statistics.median(speeds["Python loop of qpik.solve"])
            reference = statistics.median(calibrated)
            processes = statistics.median(apart)
            for label, values in speeds.items():
                speed = statistics.median(values)
                threads = label.endswith("threads=2")
                speedup = statistics.median(scaling)
                say(
                    f"| {name} | {budget} | {label} | {speed:.0f} | {speed / loop:.2f} | "
                    f"{f'{speedup:.2f}' if threads else ''} | "
                    f"{f'{speedup / reference:.2f}' if threads else ''} | "
                    f"{f'{speedup / processes:.2f}' if threads else ''} | "
                    f"{solved[label] / (count * rounds) * 100:.2f} % |"
                )
            speed = statistics.median(both)
            say(
                f"| {name} | {budget} | threads=1 in each of 2 processes | {speed:.0f} "
                f"| {speed / loop:.2f} | {processes:.2f} | {processes / reference:.2f} | 1.00 | |"
            )
            say(
                f"| {name} | {budget} | calibration: SHA-256 on 2 threads | | | {reference:.2f} "
                "| 1.00 | | |"
            )


if __name__ == "__main__":
    main()
