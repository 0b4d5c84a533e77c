"""What a task or limit adds to a step: a robot's step with and without it.

Each row adds one built-in task or limit to its robot's base step and reports the time per step
(step + integrate through ``qpik.step``, compiled) and its ratio to that robot's base step
without it, measured alternately in one process, each repeat from the same start:

* Panda: case (a) of step_speed.py on a fixed target: a pose task on the "ee" site, a posture,
  joint position and speed limits. A pointing task's goal is 30° to 40° away so that it works
  every step, a cone's axis sits on its edge.
* Panda, tendon: the same on the Panda with a fixed tendon ``joint1 - 0.5 joint3`` held at its
  starting length by an ``<equality><tendon>`` (the base step has the model, not the limit).
* Humanoid: feet held by pose tasks, the right hand pulled 1.2 m ahead, a posture, joint
  position and speed limits (the pull of ``tests/test_com_polygon.py``).

The time is the least over the repeats (timeit's rule): on a shared machine the other repeats
are slowed by the machine's other work, not by the step: between runs a ratio of medians moved
by up to 0.6 where the least moved by 0.03.

    python benchmarks/task_cost.py              # 40 repeats of 250 steps
    python benchmarks/task_cost.py --quick      # 3 repeats of 200 steps
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import mujoco
import numpy as np
from _common import add_out_option, interleaved, machine, written

import qpik
from qpik.robots import robot_spec

DT, DAMPING, POSTURE_COST = 0.01, 1e-2, 1e-2

Items = tuple[list[qpik.Task], list[qpik.Limit]]
Row = Callable[[qpik.Configuration], Items]


def panda_rows() -> dict[str, Row]:
    """The Panda's rows: each its added tasks and limits, made at the start ``config``."""

    def axis_align(config: qpik.Configuration) -> Items:
        return [qpik.AxisAlignTask("ee", direction=[0.5, 0.3, -0.8], cost=0.5)], []

    def look_at(config: qpik.Configuration) -> Items:
        ahead = config.frame_pose("ee")[:3, 3] + [0.5, 0.3, -0.2]
        return [qpik.LookAtTask("ee", point=ahead, cost=0.5)], []

    def cone(config: qpik.Configuration) -> Items:
        axis = config.frame_pose("ee")[:3, 2] + np.array([0.3, 0.0, 0.0])
        return [], [qpik.ConeLimit(config.model, "ee", direction=axis, max_angle=0.29)]

    return {
        "(none)": lambda config: ([], []),
        "AxisAlignTask": axis_align,
        "LookAtTask": look_at,
        "ConeLimit": cone,
        "KineticEnergyTask": lambda config: ([qpik.KineticEnergyTask(config.model, 1e-2)], []),
        "LowAccelerationTask": lambda config: ([qpik.LowAccelerationTask(config.model, 1e-2)], []),
        "AccelerationLimit": lambda config: ([], [qpik.AccelerationLimit(config.model, 50.0)]),
    }


def tendon_rows() -> dict[str, Row]:
    return {
        "(none)": lambda config: ([], []),
        "EqualityConstraintLimit (tendon)": lambda config: (
            [],
            [qpik.EqualityConstraintLimit(config.model)],
        ),
    }


def humanoid_rows() -> dict[str, Row]:
    feet = ["left_foot", "right_foot"]
    return {
        "(none)": lambda config: ([], []),
        "ComPolygonLimit": lambda config: (
            [],
            [qpik.ComPolygonLimit(config.model, feet=feet, margin=0.02)],
        ),
        'CollisionAvoidanceLimit ("self")': lambda config: (
            [],
            [qpik.CollisionAvoidanceLimit(config.model, "self")],
        ),
    }


def tendon_panda() -> mujoco.MjModel:
    """The Panda with a fixed tendon joint1 - 0.5 joint3 and an equality holding its length."""
    spec = robot_spec("panda")
    tendon = spec.add_tendon()
    tendon.name = "coupling"
    tendon.wrap_joint("joint1", 1.0)
    tendon.wrap_joint("joint3", -0.5)
    equality = spec.add_equality()
    equality.type, equality.name1, equality.name = mujoco.mjtEq.mjEQ_TENDON, "coupling", "couple"
    return spec.compile()


def panda_base(config: qpik.Configuration) -> Items:
    pose = qpik.PoseTask("ee")
    target = config.frame_pose("ee", "site")
    target[:3, 3] += 0.05
    pose.set_target(target)
    return [pose], []


def humanoid_base(config: qpik.Configuration) -> Items:
    tasks: list[qpik.Task] = []
    for foot in ("left_foot", "right_foot"):
        held = qpik.PoseTask(foot, "site", position_cost=10.0, orientation_cost=10.0)
        held.set_target(config.frame_pose(foot, "site"))
        tasks.append(held)
    hand = qpik.PoseTask("right_hand", "site", orientation_cost=0.0, gain=0.05)
    target = config.frame_pose("right_hand", "site")
    target[:3, 3] += [1.2, 0.0, 0.0]
    hand.set_target(target)
    return [*tasks, hand], []


ROBOTS: dict[str, tuple[Callable[[], mujoco.MjModel], Row, Callable[[], dict[str, Row]]]] = {
    "Panda": (lambda: qpik.load_robot("panda"), panda_base, panda_rows),
    "Panda, tendon": (tendon_panda, panda_base, tendon_rows),
    "Humanoid": (lambda: qpik.load_robot("humanoid"), humanoid_base, humanoid_rows),
}
"""Each robot: its model, its base step's tasks and limits besides the posture and the joint
limits, and its rows."""


def loop(robot: str, name: str) -> Callable[[int], None]:
    make_model, base, rows = ROBOTS[robot]
    model = make_model()
    config = qpik.Configuration(model)
    base_tasks, base_limits = base(config)
    tasks, limits = rows()[name](config)
    tasks = [*base_tasks, qpik.PostureTask(model, cost=POSTURE_COST), *tasks]
    limits = [
        *base_limits,
        qpik.JointPositionLimit(model),
        qpik.JointVelocityLimit(model),
        *limits,
    ]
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
    rows = [(robot, name) for robot, (_, _, names) in ROBOTS.items() for name in names()]
    times = interleaved(
        {f"{robot}/{name}": loop(robot, name) for robot, name in rows}, repeats, calls
    )
    with written(__file__, args.out, full=not args.quick) as say:
        say(
            "Step + integrate, one task or limit added to each robot's base step, "
            f"least of {repeats} x {calls}; {machine()}"
        )
        say()
        say("| robot | added | [us] | ratio to the robot's (none) |")
        say("|---|---|---:|---:|")
        for robot, name in rows:
            least, base = min(times[f"{robot}/{name}"]), min(times[f"{robot}/(none)"])
            say(f"| {robot} | {name} | {least:.1f} | {least / base:.2f} |")


if __name__ == "__main__":
    main()
