"""What tuning a live task costs: a loop that sets a new cost every step against the same loop
unchanged, and against making new tasks with that cost every step.

The Panda's pose + posture step with joint position and speed limits (step_floor.py's loop).
Setting ``task.cost`` keeps the compiled plan while the rows of nonzero cost stay the same (the
new weights are copied into the kernel); a new task rebuilds the plan on every step.

    python benchmarks/tuning_speed.py            # 15 repeats of 1000 steps
    python benchmarks/tuning_speed.py --quick    # 3 repeats of 200 steps
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np
from _common import add_out_option, interleaved, machine, median, written

import qpik

DT, DAMPING, POSTURE_COST = 0.01, 1e-2, 1e-2


def loop(kind: str) -> Callable[[int], None]:
    """``kind``: "unchanged", "set cost" (``task.cost = ...`` each step) or "new tasks"."""
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    target = config.frame_pose("ee", "site")
    target[:3, 3] += 0.05
    posture = qpik.PostureTask(model, cost=POSTURE_COST)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]

    def pose(cost: float) -> qpik.PoseTask:
        task = qpik.PoseTask("ee", position_cost=cost)
        task.set_target(target)
        return task

    tasks = [pose(1.0), posture]
    costs = (1.0 + 0.5 * np.sin(np.arange(1000) * 0.01)).tolist()  # one cost a step

    def run(calls: int) -> None:
        for i in range(calls):
            cost = costs[i % len(costs)]  # read in every loop, used in two
            if kind == "set cost":
                tasks[0].position_cost = cost
            elif kind == "new tasks":
                tasks[:] = [pose(cost), posture]
            config.integrate(qpik.step(config, tasks, DT, limits=limits, damping=DAMPING).dq)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats of 200 steps")
    add_out_option(parser)
    args = parser.parse_args()
    repeats, calls = (3, 200) if args.quick else (15, 1000)
    kinds = ("unchanged", "set cost", "new tasks")
    times = interleaved({kind: loop(kind) for kind in kinds}, repeats, calls)
    base = median(times["unchanged"])
    with written(__file__, args.out, full=not args.quick) as say:
        say(
            "Panda pose + posture with joint position and speed limits, step + integrate, "
            f"medians of {repeats} x {calls}; {machine()}"
        )
        say()
        say("| loop | [us] | / unchanged |")
        say("|---|---:|---:|")
        for kind in kinds:
            value = median(times[kind])
            say(f"| {kind} | {value:.1f} | {value / base:.2f} |")


if __name__ == "__main__":
    main()
