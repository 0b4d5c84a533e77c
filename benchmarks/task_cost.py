"""What a task or limit adds to a step: the Panda's pose + posture step with and without it.

The base step is case (a) of step_speed.py on a fixed target: a pose task on the "ee" site, a
posture, joint position and speed limits, step + integrate through ``qpik.step``, compiled.
Each row adds one built-in task or limit to it (on the "ee" site: a task's goal 30° to 40° away
so that it works every step, a cone the axis sits on the edge of) and reports the time per
step and its ratio to the base step, measured alternately in one process. The time is the
least over the repeats (timeit's rule): on a shared machine the other repeats are slowed by
the machine's other work, not by the step: between runs a ratio of medians moved by up to 0.6
where the least moved by 0.03.

    python benchmarks/task_cost.py              # 40 repeats of 250 steps
    python benchmarks/task_cost.py --quick      # 3 repeats of 200 steps
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np
from _common import add_out_option, interleaved, machine, written

import qpik

DT, DAMPING, POSTURE_COST = 0.01, 1e-2, 1e-2


def added(config: qpik.Configuration) -> dict[str, tuple[list[qpik.Task], list[qpik.Limit]]]:
    """Each row's added tasks and limits, by the row's name."""
    model = config.model
    ahead = config.frame_pose("ee")[:3, 3] + [0.5, 0.3, -0.2]
    axis = config.frame_pose("ee")[:3, 2]
    return {
        "(none)": ([], []),
        "AxisAlignTask": ([qpik.AxisAlignTask("ee", direction=[0.5, 0.3, -0.8], cost=0.5)], []),
        "LookAtTask": ([qpik.LookAtTask("ee", point=ahead, cost=0.5)], []),
        "ConeLimit": (
            [],
            [
                qpik.ConeLimit(
                    model, "ee", direction=axis + np.array([0.3, 0.0, 0.0]), max_angle=0.29
                )
            ],
        ),
    }


def loop(name: str) -> Callable[[int], None]:
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    pose = qpik.PoseTask("ee")
    target = config.frame_pose("ee", "site")
    target[:3, 3] += 0.05
    pose.set_target(target)
    tasks, limits = added(config)[name]
    tasks = [pose, qpik.PostureTask(model, cost=POSTURE_COST), *tasks]
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), *limits]
    start = config.q

    def run(calls: int) -> None:
        config.update(start)  # each repeat from the same start: the same QPs
        for _ in range(calls):
            config.integrate(qpik.step(config, tasks, DT, limits=limits, damping=DAMPING).dq)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats of 200 steps")
    add_out_option(parser)
    args = parser.parse_args()
    repeats, calls = (3, 200) if args.quick else (40, 250)
    names = list(added(qpik.Configuration(qpik.load_robot("panda"))))
    times = interleaved({name: loop(name) for name in names}, repeats, calls)
    base = min(times["(none)"])
    with written(__file__, args.out, full=not args.quick) as say:
        say(
            "Panda pose + posture + joint limits, step + integrate, one task or limit added, "
            f"least of {repeats} x {calls}; {machine()}"
        )
        say()
        say("| added | [us] | ratio |")
        say("|---|---:|---:|")
        for name in names:
            say(f"| {name} | {min(times[name]):.1f} | {min(times[name]) / base:.2f} |")


if __name__ == "__main__":
    main()
