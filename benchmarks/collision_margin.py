"""Collision margin: how close a pull into an obstacle brings two geoms, qpik against mink.

Each case pulls a hand into a geom (the target lies inside it) for a number of steps, with a
collision-avoidance limit between them and the same tasks, joint limits and speed limits in both
libraries; after every step it measures the smallest distance of the limit's pairs
(``mj_geomDistance``). A limit holds its margin when that distance never falls below it.

Cases: the humanoid's left hand pulled into its head and into its chest (feet held by pose
tasks, a light posture), and a Panda's hand pulled into a sphere in front of it. qpik runs its
default ``CollisionAvoidanceLimit`` (gain 1, restoring rows, 5 mm step rows); mink runs its
``CollisionAvoidanceLimit`` at its default gain 0.85, once with its default detection distance
(0.01 m) and once with qpik's detection distance. Speeds are the models' limits or 2 rad/s on
every joint (mink bounds the free joint with its FreeJointVelocityLimit, linear rates in the
base's frame, where qpik's are per world axis).

    python benchmarks/collision_margin.py            # 600 steps a case
    python benchmarks/collision_margin.py --quick    # 150 steps a case
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import mink
import mujoco
import numpy as np
from _common import add_out_option, machine, progress, written

import qpik

DT = 0.01
MARGIN = 0.02
DETECTION = 0.1
OBSTACLE = '<geom name="obstacle" type="sphere" size="0.08" pos="0.45 0.0 0.45"/>'


class Case(NamedTuple):
    name: str
    model: mujoco.MjModel
    hand: str  # site pulled into the geom
    into: str  # geom the target lies in
    moving: list[str]  # geoms kept off ...
    obstacles: list[str]  # ... these
    feet: bool


class Outcome(NamedTuple):
    closest: float  # [m], over every step
    final: float  # [m], after the last step


def cases() -> list[Case]:
    humanoid = qpik.load_robot("humanoid")
    arm = ["left_hand", "left_forearm"]
    body = ["head", "chest", "torso", "pelvis"]
    panda_xml = (qpik.robots.ROBOTS_DIR / "panda.xml").read_text()
    panda = mujoco.MjModel.from_xml_string(
        panda_xml.replace("<worldbody>", f"<worldbody>{OBSTACLE}", 1)
    )
    return [
        Case("humanoid: hand into head", humanoid, "left_hand", "head", arm, body, True),
        Case("humanoid: hand into chest", humanoid, "left_hand", "chest", arm, body, True),
        Case("panda: hand into sphere", panda, "ee", "obstacle", ["hand"], ["obstacle"], False),
    ]


def measure(case: Case) -> Callable[[np.ndarray], float]:
    """The smallest distance [m] between the case's pairs at a configuration."""
    limit = qpik.CollisionAvoidanceLimit(
        case.model, [(case.moving, case.obstacles)], MARGIN, detection_distance=10.0
    )
    config = qpik.Configuration(case.model)

    def closest(q: np.ndarray) -> float:
        config.update(q)
        return float(limit.distances(config).min())

    return closest


def speed_limits(model: mujoco.MjModel, slow: bool) -> dict[str, float | tuple[float, float]]:
    """Each joint's speed limit: the model's, or 2 rad/s (free joint: 0.5 m/s, 2 rad/s)."""
    limit = qpik.JointVelocityLimit(model)
    speeds: dict[str, float | tuple[float, float]] = {}
    for joint in limit.joints:
        first = int(np.flatnonzero(limit.dofs == model.jnt_dofadr[joint])[0])
        if model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_FREE:
            linear, angular = limit.max_velocity[first], limit.max_velocity[first + 3]
            speeds[model.joint(joint).name] = (0.5, 2.0) if slow else (linear, angular)
        else:
            speeds[model.joint(joint).name] = 2.0 if slow else float(limit.max_velocity[first])
    return speeds


def run_qpik(case: Case, steps: int, slow: bool) -> Outcome:
    model = case.model
    config = qpik.Configuration(model)
    tasks: list[qpik.Task] = []
    if case.feet:
        for site in ("left_foot", "right_foot"):
            foot = qpik.PoseTask(site, "site", 10.0, 10.0)
            foot.set_target_from_configuration(config)
            tasks.append(foot)
    hand = qpik.RelativePoseTask(case.hand, "site", case.into, "geom", 1.0, 0.0)
    hand.set_target(np.eye(4))
    posture = qpik.PostureTask(model, cost=1e-2)
    tasks += [hand, posture]
    limits = [
        qpik.JointPositionLimit(model),
        qpik.JointVelocityLimit(model, speed_limits(model, slow)),
        qpik.CollisionAvoidanceLimit(
            model, [(case.moving, case.obstacles)], MARGIN, detection_distance=DETECTION
        ),
    ]
    closest = measure(case)
    distances = []
    for i in range(steps):
        result = qpik.step(config, tasks, DT, limits)
        config.integrate(result.dq)
        distances.append(closest(config.q))
        progress(f"{case.name}, qpik, {'slow' if slow else 'model speeds'}", i + 1, steps)
    return Outcome(min(distances), distances[-1])


def run_mink(case: Case, steps: int, slow: bool, detection: float | None) -> Outcome:
    model = case.model
    config = mink.Configuration(model)
    home = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    config.update(model.key_qpos[home] if home >= 0 else model.qpos0)
    tasks: list[mink.Task] = []
    if case.feet:
        for site in ("left_foot", "right_foot"):
            foot = mink.FrameTask(site, "site", 10.0, 10.0)
            foot.set_target_from_configuration(config)
            tasks.append(foot)
    hand = mink.RelativeFrameTask(case.hand, "site", case.into, "geom", 1.0, 0.0)
    hand.set_target(mink.SE3.identity())
    posture = mink.PostureTask(model, cost=1e-2)
    posture.set_target_from_configuration(config)
    tasks += [hand, posture]
    speeds = speed_limits(model, slow)
    hinges = {name: v for name, v in speeds.items() if isinstance(v, float)}
    limits: list[mink.Limit] = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, hinges)]
    for name, v in speeds.items():
        if isinstance(v, tuple):
            linear, angular = v
            limits.append(mink.FreeJointVelocityLimit(model, [linear] * 3, [angular] * 3, name))
    options = {} if detection is None else {"collision_detection_distance": detection}
    limits.append(
        mink.CollisionAvoidanceLimit(
            model,
            [(case.moving, case.obstacles)],
            minimum_distance_from_collisions=MARGIN,
            **options,
        )
    )
    closest = measure(case)
    distances = []
    label = f"{case.name}, mink, detection {detection or 'default'}, {'slow' if slow else 'model'}"
    for i in range(steps):
        velocity = mink.solve_ik(config, tasks, DT, "daqp", damping=1e-4, limits=limits)
        config.integrate_inplace(velocity, DT)
        distances.append(closest(config.q))
        progress(label, i + 1, steps)
    return Outcome(min(distances), distances[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="150 steps a case")
    add_out_option(parser)
    args = parser.parse_args()
    steps = 150 if args.quick else 600
    with written(__file__, args.out, full=not args.quick) as say:
        say(machine())
        say(
            f"margin {MARGIN * 1000:.0f} mm, dt {DT} s, {steps} steps a case; speeds: the models' "
            "limits (humanoid 12 rad/s, panda 2.2-2.6 rad/s) or 2 rad/s on every joint"
        )
        say()
        say("| case | speeds | limit | closest [mm] | final [mm] | below margin [mm] |")
        say("|---|---|---|---|---|---|")
        for case in cases():
            for slow in (False, True):
                rows = [
                    (f"qpik (detection {DETECTION} m)", run_qpik(case, steps, slow)),
                    ("mink (default detection 0.01 m)", run_mink(case, steps, slow, None)),
                    (f"mink (detection {DETECTION} m)", run_mink(case, steps, slow, DETECTION)),
                ]
                for label, outcome in rows:
                    below = max(0.0, MARGIN - outcome.closest) * 1000
                    speeds = "2 rad/s" if slow else "model"
                    say(
                        f"| {case.name} | {speeds} | {label} | {outcome.closest * 1000:.2f} "
                        f"| {outcome.final * 1000:.2f} | {below:.2f} |",
                        flush=True,
                    )


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
