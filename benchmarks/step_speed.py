"""Median time of one differential-IK step (step + integrate), qpik against mink, same problems.

Both libraries get the same MuJoCo model, the same pose targets moving on circles, a posture
task, joint position limits and the model's joint speed limits, and daqp; qpik's damping λ is
mink's damping λ² (mink adds its damping to H linearly). The two run alternately in one
process, several repeats, and the table reports medians and the ratio qpik/mink.

    python benchmarks/step_speed.py            # full run
    python benchmarks/step_speed.py --quick    # a short run (CI smoke test)
    python benchmarks/step_speed.py --profile  # where qpik's time goes, per function
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import version

import mink
import mujoco
import numpy as np
from _common import machine, median, per_call_us

import qpik

DT = 0.01
DAMPING = 1e-2
POSTURE_COST = 1e-2


@dataclass
class Case:
    name: str
    robot: str
    frames: list[tuple[str, str, float]]  # frame, kind, orientation cost


CASES = [
    Case("(a) panda: pose + posture", "panda", [("ee", "site", 1.0)]),
    Case("(b) ur5e: pose + posture", "ur5e", [("ee", "site", 1.0)]),
    Case(
        "(c) quad_panda, 34 DOF: 6 frame tasks + posture",
        "quad_panda",
        [
            ("arm1_ee", "site", 1.0),
            ("arm2_ee", "site", 1.0),
            ("arm3_ee", "site", 1.0),
            ("arm4_ee", "site", 1.0),
            ("torso", "body", 1.0),
            ("arm1_link4", "body", 0.0),
        ],
    ),
]


def targets(config: qpik.Configuration, frames: list[tuple[str, str, float]], n: int) -> list:
    """For each step, each frame's target: its home pose shifted along a 5 cm circle."""
    homes = [config.frame_pose(frame, kind) for frame, kind, _ in frames]  # type: ignore[arg-type]
    sequence = []
    for k in range(n):
        angle = 2 * np.pi * k / 200
        offset = 0.05 * np.array([np.cos(angle) - 1.0, np.sin(angle), 0.5 * np.sin(angle)])
        poses = []
        for home in homes:
            pose = home.copy()
            pose[:3, 3] += offset
            poses.append(pose)
        sequence.append(poses)
    return sequence


def speed_limits(model: mujoco.MjModel) -> dict[str, float]:
    limit = qpik.JointVelocityLimit(model)
    return {
        model.joint(j).name: float(v) for j, v in zip(limit.joints, limit.max_velocity, strict=True)
    }


def qpik_loop(case: Case, poses: list) -> Callable[[int], None]:
    model = qpik.load_robot(case.robot)
    config = qpik.Configuration(model)
    tasks: list[qpik.Task] = [
        qpik.PoseTask(frame, kind, orientation_cost=cost)  # type: ignore[arg-type]
        for frame, kind, cost in case.frames
    ]
    tasks.append(qpik.PostureTask(model, cost=POSTURE_COST))
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    state = {"k": 0}

    def run(calls: int) -> None:
        for _ in range(calls):
            for task, pose in zip(tasks, poses[state["k"] % len(poses)], strict=False):
                task.set_target(pose)  # type: ignore[attr-defined]
            result = qpik.step(config, tasks, DT, limits=limits, damping=DAMPING)
            config.integrate(result.dq)
            state["k"] += 1

    return run


def mink_loop(case: Case, poses: list) -> Callable[[int], None]:
    model = qpik.load_robot(case.robot)
    config = mink.Configuration(model)
    config.update_from_keyframe("home")
    tasks = [
        mink.FrameTask(frame, kind, position_cost=1.0, orientation_cost=cost)
        for frame, kind, cost in case.frames
    ]
    posture = mink.PostureTask(model, cost=POSTURE_COST)
    posture.set_target_from_configuration(config)
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, speed_limits(model))]
    se3 = [[mink.SE3.from_matrix(pose) for pose in step] for step in poses]
    state = {"k": 0}

    def run(calls: int) -> None:
        for _ in range(calls):
            for task, pose in zip(tasks, se3[state["k"] % len(se3)], strict=True):
                task.set_target(pose)
            velocity = mink.solve_ik(
                config, [*tasks, posture], DT, "daqp", damping=DAMPING**2, limits=limits
            )
            config.integrate_inplace(velocity, DT)
            state["k"] += 1

    return run


def measure(case: Case, repeats: int, calls: int) -> tuple[float, float]:
    config = qpik.Configuration(qpik.load_robot(case.robot))
    poses = targets(config, case.frames, 400)
    ours, theirs = qpik_loop(case, poses), mink_loop(case, poses)
    ours(50)
    theirs(50)
    qpik_times, mink_times = [], []
    for _ in range(repeats):
        qpik_times.append(per_call_us(ours, calls))
        mink_times.append(per_call_us(theirs, calls))
    return median(qpik_times), median(mink_times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats of 100 steps")
    parser.add_argument("--profile", action="store_true", help="profile qpik on case (a)")
    args = parser.parse_args()
    if args.profile:
        case = CASES[0]
        poses = targets(qpik.Configuration(qpik.load_robot(case.robot)), case.frames, 400)
        run = qpik_loop(case, poses)
        run(100)
        profiler = cProfile.Profile()
        profiler.runcall(run, 5000)
        pstats.Stats(profiler).sort_stats("tottime").print_stats(20)
        return
    repeats, calls = (3, 100) if args.quick else (15, 500)
    print(f"step + integrate, median of {repeats} repeats of {calls} steps; {machine()}")
    versions = f"qpik {qpik.__version__}, mink {version('mink')}, mujoco {mujoco.__version__}"
    print(f"{versions}, daqp {version('daqp')} in both")
    print()
    print("| problem | qpik [us] | mink [us] | qpik/mink |")
    print("|---|---:|---:|---:|")
    for case in CASES:
        ours, theirs = measure(case, repeats, calls)
        print(f"| {case.name} | {ours:.1f} | {theirs:.1f} | {ours / theirs:.2f} |")


if __name__ == "__main__":
    main()
