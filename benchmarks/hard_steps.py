"""Hard steps: refusal and silent-error rates per QP backend at large costs and small damping.

Each row draws random steps of the Panda or the mobile base (diffdrive_arm, with its no-slip
and wheel-speed rows) toward targets up to 0.5 m away, with the pose task's cost and the
damping of the row. A step is refused when ``qpik.step`` raises ``NoSolutionFound``; it is
wrong when it is accepted but breaks a bound, a row or a range by more than 1e-6 (a speed by
more than 1e-6 of its limit). Every problem here is feasible (no motion is), so every
refusal is a refusal of valid input.

    python benchmarks/hard_steps.py            # 100 steps per row
    python benchmarks/hard_steps.py --quick    # 20 steps per row
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import add_out_option, machine, progress, written

import qpik
from qpik.solve import random_configuration

ROWS = (
    ("panda", 1e4, 1e-2),
    ("panda", 3e7, 1e-2),
    ("panda", 1e3, 1e-6),
    ("diffdrive_arm", 1.0, 1e-2),
    ("diffdrive_arm", 1e4, 1e-2),
    ("diffdrive_arm", 3e7, 1e-2),
)
SOLVERS = [
    s
    for s in ("daqp", "osqp", "clarabel", "proxqp", "quadprog")
    if s in qpik.qp.backends.installed_solvers()
]


def case(rng: np.random.Generator, model: object, mobile: bool, cost: float) -> tuple:
    q = random_configuration(model, rng)  # type: ignore[arg-type]
    if mobile:
        q[:3] = rng.uniform(-2, 2, 3)
    config = qpik.Configuration(model, q)  # type: ignore[arg-type]
    task = qpik.PoseTask("ee", "site", cost, cost)
    target = config.frame_pose("ee")
    target[:3, 3] += rng.uniform(-0.5, 0.5, 3)
    task.set_target(target)
    limits = [
        qpik.JointPositionLimit(model),
        qpik.JointVelocityLimit(model, None if mobile else 2.0),
    ]  # type: ignore[arg-type]
    if mobile:
        limits.append(qpik.DiffDriveBase(model, max_wheel_speed=10.0))  # type: ignore[arg-type]
    return config, [task, qpik.PostureTask(model, 1e-3)], limits  # type: ignore[arg-type]


def wrong(config: qpik.Configuration, result: qpik.StepResult, limits: list) -> bool:
    problem = result.problem
    if np.max(np.maximum(problem.lower - result.dq, result.dq - problem.upper), initial=0) > 1e-9:
        return True
    for limit in limits:
        for label, value in limit.violation(config.q, result.dq, result.dt).items():
            if value > (1.0 + 1e-6 if label == "speed/lim" else 1e-6):
                return True
    return False


def rates(robot: str, cost: float, damping: float, solver: str, steps: int) -> tuple[float, float]:
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(0)
    refused = bad = 0
    for _ in range(steps):
        config, tasks, limits = case(rng, model, robot == "diffdrive_arm", cost)
        try:
            result = qpik.step(config, tasks, 0.01, limits=limits, damping=damping, solver=solver)
        except qpik.NoSolutionFound:
            refused += 1
            continue
        bad += wrong(config, result, limits)
    return refused / steps, bad / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20 steps per row")
    add_out_option(parser)
    args = parser.parse_args()
    steps = 20 if args.quick else 100
    with written(__file__, args.out, full=not args.quick) as say:
        say(f"{steps} steps per row; {machine()}")
        say()
        say("| robot, pose cost, damping | backend | refused | wrong |")
        say("|---|---|---:|---:|")
        for k, (robot, cost, damping) in enumerate(ROWS):
            for solver in SOLVERS:
                refused, bad = rates(robot, cost, damping, solver, steps)
                say(
                    f"| {robot}, {cost:g}, {damping:g} | {solver} | {refused:.0%} | {bad:.0%} |",
                    flush=True,
                )
            progress("rows", k + 1, len(ROWS))


if __name__ == "__main__":
    main()
