"""A floor for a Python-level step: case (a) of step_speed.py hand-fused, measured beside qpik.

The Panda's pose + posture step with joint position and speed limits, written as one function
on preallocated arrays: MuJoCo's C calls, the same error, Jacobian and QP, one daqp call, no
validation, no diagnostics, no objects. Whatever qpik.step costs above this is the price of its
API (checked inputs, a Problem and a StepResult per step, limits and tasks as objects); what
this costs is what Python's per-call overhead leaves for any library.

    python benchmarks/step_floor.py              # 15 repeats of 1000 steps
    python benchmarks/step_floor.py --quick      # 3 repeats of 200 steps
"""

from __future__ import annotations

import argparse

import daqp
import mujoco
import numpy as np
from _common import add_out_option, interleaved, machine, median, written

import qpik
from qpik import se3

DT, DAMPING, POSTURE_COST = 0.01, 1e-2, 1e-2


def fused_loop():  # type: ignore[no-untyped-def]
    model = qpik.load_robot("panda")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    home = data.qpos.copy()
    position, rotation = data.site_xpos[0], data.site_xmat[0]
    target_position = position + 0.05
    target_quaternion = np.empty(4)
    mujoco.mju_mat2Quat(target_quaternion, rotation)
    low, high = model.jnt_range[:, 0].copy(), model.jnt_range[:, 1].copy()
    speed = qpik.JointVelocityLimit(model).max_velocity * DT
    no_rows, sense = np.zeros((0, 7)), np.zeros(7, dtype=np.intc)
    jacobian, target = np.empty((13, 7)), np.empty(13)
    jacobian[6:] = POSTURE_COST * np.eye(7)
    quaternion, angular, posture = np.empty(4), np.empty((3, 7)), np.empty(7)

    def run(calls: int) -> None:
        for _ in range(calls):
            np.subtract(target_position, position, out=target[:3])
            mujoco.mju_mat2Quat(quaternion, rotation)
            mujoco.mju_negQuat(quaternion, quaternion)
            mujoco.mju_mulQuat(quaternion, target_quaternion, quaternion)
            mujoco.mju_quat2Vel(target[3:6], quaternion, 1.0)
            mujoco.mj_jacSite(model, data, jacobian[:3], angular, 0)
            np.matmul(se3.right_jacobian_inverse(target[3:6]), angular, out=jacobian[3:6])
            mujoco.mj_differentiatePos(model, posture, 1.0, data.qpos, home)
            np.multiply(posture, POSTURE_COST, out=target[6:])
            hessian = jacobian.T @ jacobian
            hessian.flat[::8] += DAMPING**2
            linear = target @ jacobian
            np.negative(linear, out=linear)
            lower = np.maximum(low - data.qpos, -speed)
            upper = np.minimum(high - data.qpos, speed)
            dq, _, _, _ = daqp.solve(hessian, linear, no_rows, upper, lower, sense)
            mujoco.mj_integratePos(model, data.qpos, dq, 1.0)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)

    return run


def qpik_loop():  # type: ignore[no-untyped-def]
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    task = qpik.PoseTask("ee")
    target = config.frame_pose("ee", "site")
    target[:3, 3] += 0.05
    task.set_target(target)
    tasks = [task, qpik.PostureTask(model, cost=POSTURE_COST)]
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]

    def run(calls: int) -> None:
        for _ in range(calls):
            config.integrate(qpik.step(config, tasks, DT, limits=limits, damping=DAMPING).dq)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats of 200 steps")
    add_out_option(parser)
    args = parser.parse_args()
    repeats, calls = (3, 200) if args.quick else (15, 1000)
    times = interleaved({"fused": fused_loop(), "qpik": qpik_loop()}, repeats, calls)
    with written(__file__, args.out, full=not args.quick) as say:
        say(
            "Panda pose + posture, fixed target, step + integrate, "
            f"medians of {repeats} x {calls}; {machine()}"
        )
        say()
        say("| loop | [us] |")
        say("|---|---:|")
        say(f"| hand-fused floor | {median(times['fused']):.1f} |")
        say(f"| qpik.step + integrate | {median(times['qpik']):.1f} |")


if __name__ == "__main__":
    main()
