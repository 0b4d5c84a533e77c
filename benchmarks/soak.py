"""Soak: many steps toward random moving targets on each bundled robot; limits, NaN, memory.

Every 100 steps the target jumps to the pose of a random configuration, one time in four
pushed out of reach; in between it drifts. After every step the configuration must be inside
its joint ranges (to 1e-9) and the step within its speed limits (to 1e-9), with no NaN or
infinity; the resident memory is read after a warm-up and at the end.

    python benchmarks/soak.py              # 100,000 steps per robot
    python benchmarks/soak.py --quick      # 5,000 steps per robot
"""

from __future__ import annotations

import argparse
import os
import time
from typing import NamedTuple

import numpy as np
from _common import machine, progress

import qpik
from qpik.solve import random_configuration

DT = 0.01


class SoakReport(NamedTuple):
    robot: str
    steps: int
    position_violation: float
    velocity_violation: float
    non_finite: int
    rss_start_mb: float
    rss_end_mb: float
    seconds: float


def resident_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc)."""
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def soak(robot: str, steps: int, seed: int = 0, report_progress: bool = False) -> SoakReport:
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(seed)
    config = qpik.Configuration(model)
    probe = qpik.Configuration(model)
    sites = [model.site(i).name for i in range(model.nsite)]
    tasks: list[qpik.Task] = [qpik.PoseTask(site, "site") for site in sites]
    tasks.append(qpik.PostureTask(model, cost=1e-2))
    position, velocity = qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)
    limits = [position, velocity]
    worst_position = worst_velocity = 0.0
    non_finite = 0
    rss_start = 0.0
    start = time.perf_counter()
    for k in range(steps):
        if k % 100 == 0:
            probe.update(random_configuration(model, rng))
            stretch = 2.0 if rng.random() < 0.25 else 1.0
            goals = []
            for site in sites:
                pose = probe.frame_pose(site, "site")
                pose[:3, 3] *= stretch
                goals.append(pose)
        for task, goal in zip(tasks, goals, strict=False):
            goal[:3, 3] += rng.normal(scale=1e-3, size=3)
            task.set_target(goal)  # type: ignore[attr-defined]
        result = qpik.step(config, tasks, DT, limits=limits)
        non_finite += int(not np.isfinite(result.dq).all())
        worst_velocity = max(worst_velocity, velocity.speed_violation(result.dq, DT))
        config.integrate(result.dq)
        worst_position = max(worst_position, position.range_violation(config.q))
        if k == min(1000, steps // 2):
            rss_start = resident_mb()
        if report_progress:
            progress(robot, k + 1, steps)
    return SoakReport(
        robot,
        steps,
        worst_position,
        worst_velocity,
        non_finite,
        rss_start,
        resident_mb(),
        time.perf_counter() - start,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5,000 steps per robot")
    args = parser.parse_args()
    steps = 5_000 if args.quick else 100_000
    print(f"{steps} steps per robot, dt {DT} s, daqp; {machine()}")
    print()
    print(
        "| robot | steps | range violation [rad] | speed violation [rad] | non-finite "
        "| memory after warm-up → end [MB] | time [s] |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for robot in qpik.bundled_robots():
        r = soak(robot, steps, report_progress=True)
        print(
            f"| {r.robot} | {r.steps} | {r.position_violation:.1e} | {r.velocity_violation:.1e} "
            f"| {r.non_finite} | {r.rss_start_mb:.1f} → {r.rss_end_mb:.1f} | {r.seconds:.1f} |"
        )


if __name__ == "__main__":
    main()
