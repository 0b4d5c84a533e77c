"""Frames per second of qpik.track (the frame loop in the compiled core) against Python loops of
the same frames: set_target, then a step and its integration.

step_speed.py's cases (a) Panda and (d) humanoid: its tasks, targets moving on circles, joint
position and speed limits, one step per frame. "step + integrate" is the user's loop of
``qpik.step`` and ``Configuration.integrate``; "core loop" is step_speed.py's loop of the
compiled core alone (no argument checks, targets set without their checks), the least a Python
loop can cost. track checks every target before it moves. They run alternately in one process,
several repeats; the table reports medians and track's frames/s over each loop's.

    python benchmarks/track_speed.py            # 15 repeats of 1000 frames
    python benchmarks/track_speed.py --quick    # 3 repeats of 200 frames
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np
from _common import add_out_option, interleaved, machine, median, written
from step_speed import (
    CASES,
    DAMPING,
    DT,
    Case,
    core_loop,
    qpik_loop,
    qpik_tasks,
    stepper_loop,
    targets,
)

import qpik

LOOPS: dict[str, Callable[[Case, list], Callable[[int], None] | None]] = {
    "step + integrate": qpik_loop,
    "Stepper": stepper_loop,
    "core loop": core_loop,
}
"""The Python loops track is measured against, each made from a case and its targets."""


def track_loop(case: Case, poses: list) -> Callable[[int], None]:
    """qpik.track over the first ``calls`` frames of ``poses`` (an array per task, as a user
    holds them), from where the last call ended."""
    model = qpik.load_robot(case.robot)
    config = qpik.Configuration(model)
    tasks = qpik_tasks(case, config)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    moving = tasks[: len(case.frames)]
    rows = {task: np.array([frame[i] for frame in poses]) for i, task in enumerate(moving)}

    def run(calls: int) -> None:
        frames = {task: values[:calls] for task, values in rows.items()}
        qpik.track(config, tasks, frames, limits, dt=DT, damping=DAMPING)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats of 200 frames")
    add_out_option(parser)
    args = parser.parse_args()
    repeats, calls = (3, 200) if args.quick else (15, 1000)
    cases = [case for case in CASES if case.robot in ("panda", "humanoid")]
    results = []
    for case in cases:
        poses = targets(qpik.Configuration(qpik.load_robot(case.robot)), case.frames, calls)
        loops = {name: make(case, poses) for name, make in LOOPS.items()}
        runs = {name: loop for name, loop in loops.items() if loop is not None}
        results.append(
            (case, interleaved({**runs, "track": track_loop(case, poses)}, repeats, calls))
        )
    with written(__file__, args.out, full=not args.quick) as say:
        say(f"frames/s, one step per frame, medians of {repeats} x {calls} frames; {machine()}")
        say()
        say("| case | loop | frames/s | track / loop |")
        say("|---|---|---:|---:|")
        for case, times in results:
            track = median(times["track"])
            for name, values in times.items():
                per_frame = median(values)
                say(f"| {case.name} | {name} | {1e6 / per_frame:,.0f} | {per_frame / track:.2f} |")


if __name__ == "__main__":
    main()
