"""Median time of one differential-IK step (step + integrate): qpik against mink and PlaCo.

qpik and mink get the same MuJoCo model, the same pose targets moving on circles, a posture
task, joint position limits and the model's joint speed limits, and daqp (the humanoid also
holds its feet where they start, cost 10, and its centre of mass over them, cost [1, 1, 0], its
posture weighing the joints only; mink bounds the floating base's speed with its
FreeJointVelocityLimit, whose linear box is in the base's frame where qpik's is in the world
frame); qpik's damping λ is
mink's damping λ² (mink adds its damping to H linearly). PlaCo (pinocchio, its own QP) gets
robots/NAME.urdf, the same kinematics, with the same targets, posture weight, joint and speed
limits; it runs where a URDF exists (not quad_panda). "core" is qpik's compiled core alone on
the same steps, without the Python API around it (what a step costs before StepResult,
Problem, argument checks and set_target's checks); "Stepper" is :class:`qpik.Stepper` on the
same tasks and limits, targets set by ``set_target``. They run alternately in one process,
several repeats, and the table reports medians and the ratios.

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
from pathlib import Path

import mink
import mujoco
import numpy as np
from _common import add_out_option, machine, median, per_call_us, written

import qpik

ROBOTS_DIR = Path(__file__).resolve().parents[1] / "robots"
DT = 0.01
DAMPING = 1e-2
POSTURE_COST = 1e-2
FEET = ("left_foot", "right_foot")
FOOT_COST = 10.0
COM_COST = [1.0, 1.0, 0.0]
BALANCE_POSTURE_COST = 1e-3


@dataclass
class Case:
    name: str
    robot: str
    frames: list[tuple[str, str, float]]  # frame, kind, orientation cost (targets moving)
    balance: bool = False  # feet held, centre of mass over them, posture on the joints only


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
    Case(
        "(d) humanoid, 37 DOF: hand + feet + CoM + posture",
        "humanoid",
        [("right_hand", "site", 1.0)],
        balance=True,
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


def speed_limits(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """qpik's default speed limits per joint, one per degree of freedom [rad/s or m/s]."""
    limit = qpik.JointVelocityLimit(model)
    by_dof = dict(zip(np.asarray(limit.dofs).tolist(), limit.max_velocity.tolist(), strict=True))
    widths = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3}
    speeds = {}
    for joint in limit.joints:
        start = int(model.jnt_dofadr[joint])
        width = widths.get(int(model.jnt_type[joint]), 1)
        speeds[model.joint(joint).name] = np.array([by_dof[d] for d in range(start, start + width)])
    return speeds


def posture_cost(case: Case, model: mujoco.MjModel) -> float | list[float]:
    """The posture's cost: on the joints only (not the floating base) for a balancing case."""
    return [0.0] * 6 + [BALANCE_POSTURE_COST] * (model.nv - 6) if case.balance else POSTURE_COST


def qpik_tasks(case: Case, config: qpik.Configuration) -> list[qpik.Task]:
    """The moving frames' pose tasks first (in ``case.frames``' order), then the rest."""
    model = config.model
    tasks: list[qpik.Task] = [
        qpik.PoseTask(frame, kind, orientation_cost=cost)  # type: ignore[arg-type]
        for frame, kind, cost in case.frames
    ]
    if case.balance:
        for foot in FEET:
            task = qpik.PoseTask(foot, "site", FOOT_COST, FOOT_COST)
            task.set_target_from_configuration(config)
            tasks.append(task)
        com = qpik.ComTask(cost=COM_COST)
        com.set_target(config.data.subtree_com[0])
        tasks.append(com)
    tasks.append(qpik.PostureTask(model, cost=posture_cost(case, model)))
    return tasks


def qpik_loop(case: Case, poses: list) -> Callable[[int], None]:
    model = qpik.load_robot(case.robot)
    config = qpik.Configuration(model)
    tasks = qpik_tasks(case, config)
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


def stepper_loop(case: Case, poses: list) -> Callable[[int], None]:
    """qpik's Stepper: the same tasks and limits bound once, targets set by set_target."""
    model = qpik.load_robot(case.robot)
    config = qpik.Configuration(model)
    tasks = qpik_tasks(case, config)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    stepper = qpik.Stepper(config, tasks, limits, dt=DT, damping=DAMPING)
    state = {"k": 0}

    def run(calls: int) -> None:
        for _ in range(calls):
            for task, pose in zip(tasks, poses[state["k"] % len(poses)], strict=False):
                task.set_target(pose)  # type: ignore[attr-defined]
            stepper.step()
            state["k"] += 1

    return run


def core_loop(case: Case, poses: list) -> Callable[[int], None] | None:
    """qpik's compiled core alone: the same step and integration without the Python API around
    them (no StepResult or Problem, no argument checks; targets set without se3's checks)."""
    if not qpik.compiled.AVAILABLE:
        return None
    model = qpik.load_robot(case.robot)
    config = qpik.Configuration(model)
    tasks = qpik_tasks(case, config)
    for task in tasks[: len(case.frames)]:
        task.set_target_from_configuration(config)  # type: ignore[attr-defined]
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    plan = qpik.compiled.plan_for(config, tasks, limits)
    if plan is None:  # a task the core does not cover
        return None
    state = {"k": 0}

    def run(calls: int) -> None:
        for _ in range(calls):
            for index, pose in enumerate(poses[state["k"] % len(poses)]):
                plan.core.set_target(index, pose)
            record = plan.core.step(DT, DAMPING, None)
            config.integrate(record[: model.nv])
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
    held: list[mink.Task] = []
    if case.balance:
        for foot in FEET:
            task = mink.FrameTask(foot, "site", position_cost=FOOT_COST, orientation_cost=FOOT_COST)
            task.set_target_from_configuration(config)
            held.append(task)
        com = mink.ComTask(cost=COM_COST)
        com.set_target(config.data.subtree_com[0].copy())
        held.append(com)
    posture = mink.PostureTask(model, cost=posture_cost(case, model))
    posture.set_target_from_configuration(config)
    held.append(posture)
    free = {model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == 0}
    speeds = speed_limits(model)
    limits: list[mink.Limit] = [
        mink.ConfigurationLimit(model),
        mink.VelocityLimit(model, {n: v for n, v in speeds.items() if n not in free}),
    ]
    for name in free & speeds.keys():  # mink bounds its linear speed in the base's frame
        linear, angular = speeds[name][:3], speeds[name][3:]
        limits.append(mink.FreeJointVelocityLimit(model, linear, angular, joint_name=name))
    se3 = [[mink.SE3.from_matrix(pose) for pose in step] for step in poses]
    state = {"k": 0}

    def run(calls: int) -> None:
        for _ in range(calls):
            for task, pose in zip(tasks, se3[state["k"] % len(se3)], strict=True):
                task.set_target(pose)
            velocity = mink.solve_ik(
                config, [*tasks, *held], DT, "daqp", damping=DAMPING**2, limits=limits
            )
            config.integrate_inplace(velocity, DT)
            state["k"] += 1

    return run


def placo_loop(case: Case, poses: list) -> Callable[[int], None] | None:
    """PlaCo on robots/NAME.urdf, or None without a URDF (or without placo)."""
    urdf = ROBOTS_DIR / f"{case.robot}.urdf"
    try:
        import placo
    except ImportError:
        return None
    if not urdf.is_file():
        return None
    model = qpik.load_robot(case.robot)
    home = qpik.Configuration(model).q
    robot = placo.RobotWrapper(str(urdf), placo.Flags.ignore_collisions)
    joints = {model.joint(j).name: float(home[model.jnt_qposadr[j]]) for j in range(model.njnt)}
    for name, value in joints.items():
        robot.set_joint(name, value)
    robot.update_kinematics()
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(True)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(True)
    solver.dt = DT
    for name, speed in speed_limits(model).items():
        robot.set_velocity_limit(name, float(speed[0]))
    tasks = []
    for frame, _, cost in case.frames:
        task = solver.add_frame_task(frame, robot.get_T_world_frame(frame))
        task.configure(frame, "soft", 1.0, max(cost, 1e-12))
        tasks.append(task)
    posture = solver.add_joints_task()
    posture.set_joints(joints)
    posture.configure("posture", "soft", POSTURE_COST)
    state = {"k": 0}

    def run(calls: int) -> None:
        for _ in range(calls):
            for task, pose in zip(tasks, poses[state["k"] % len(poses)], strict=True):
                task.T_world_frame = pose
            solver.solve(True)
            robot.update_kinematics()
            state["k"] += 1

    return run


def measure(case: Case, repeats: int, calls: int) -> list[float | None]:
    """Medians [us] of qpik.step, qpik.Stepper, mink, PlaCo and qpik's core alone (None where
    one cannot run)."""
    config = qpik.Configuration(qpik.load_robot(case.robot))
    poses = targets(config, case.frames, 400)
    loops = [qpik_loop(case, poses), stepper_loop(case, poses), mink_loop(case, poses)]
    loops += [placo_loop(case, poses), core_loop(case, poses)]
    for loop in loops:
        if loop is not None:
            loop(50)
    times: list[list[float]] = [[] for _ in loops]
    for _ in range(repeats):
        for loop, samples in zip(loops, times, strict=True):
            if loop is not None:
                samples.append(per_call_us(loop, calls))
    return [median(samples) if samples else None for samples in times]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats of 100 steps")
    parser.add_argument("--profile", action="store_true", help="profile qpik on case (a)")
    add_out_option(parser)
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
    with written(__file__, args.out, full=not args.quick) as say:
        say(f"step + integrate, median of {repeats} repeats of {calls} steps; {machine()}")
        versions = f"qpik {qpik.__version__}, mink {version('mink')}, mujoco {mujoco.__version__}"
        core = "compiled core" if qpik.compiled.AVAILABLE else f"Python ({qpik.compiled.REASON})"
        say(f"{versions}, daqp {version('daqp')} in both; placo {_placo_version()}; qpik: {core}")
        say()
        say(
            "| problem | qpik [us] | Stepper [us] | mink [us] | placo [us] | qpik/mink "
            "| Stepper/mink | qpik/placo | Stepper/placo | core [us] |"
        )
        say("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for case in CASES:
            ours, stepper, theirs, placo, core = measure(case, repeats, calls)
            assert ours is not None and stepper is not None and theirs is not None
            cells = [f"{ours:.1f}", f"{stepper:.1f}", f"{theirs:.1f}"]
            cells.append("-" if placo is None else f"{placo:.1f}")
            cells += [f"{ours / theirs:.2f}", f"{stepper / theirs:.3f}"]
            for time in (ours, stepper):
                cells.append("-" if placo is None else f"{time / placo:.2f}")
            cells.append("-" if core is None else f"{core:.1f}")
            say(f"| {case.name} | {' | '.join(cells)} |")


def _placo_version() -> str:
    try:
        return version("placo")
    except Exception:
        return "not installed"


if __name__ == "__main__":
    main()
