"""Position-IK solve rate and time on random reachable poses: qpik.solve, TRAC-IK, a mink loop.

The TRAC-IK protocol: random joint configurations drawn uniformly within the joint limits, their
forward-kinematics poses as targets, the mid-range configuration as seed, a 1e-5 tolerance
(position [m] and orientation [rad]) and a 5 ms budget per target. Success rate and mean wall
time over all targets, failures included, for each solver on the same targets.

* qpik: ``qpik.solve`` given only the joint position limits, tolerance, budget and seed; its
  defaults with a time budget are daqp, damping 5e-3, a trust region of 0.5 rad per joint and
  step, and restarts from random configurations within the limits while the budget lasts.
* TRAC-IK: ``pytracik`` (Speed mode) on robots/NAME.urdf, the same kinematics as the MJCF;
  its own tolerance check is on its twist error, so every answer is re-checked here on the
  MJCF with the same test as the others.
* mink: one seed, ``solve_ik`` + ``integrate_inplace`` until the tolerance or the budget.

    python benchmarks/solve_rate.py              # 10,000 targets per robot
    python benchmarks/solve_rate.py --quick      # 200 targets per robot
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import mink
import mujoco
import numpy as np
from _common import add_out_option, machine, progress, written

import qpik
from qpik.solve import random_configuration

ROBOTS_DIR = Path(__file__).resolve().parents[1] / "robots"
TOL = 1e-5
BUDGET = 5e-3
ROBOTS = {"panda": "link0", "ur5e": "base"}


def pose_error(config: qpik.Configuration, q: np.ndarray, target: np.ndarray) -> float:
    """Largest of the position [m] and orientation [rad] errors of site "ee" at ``q``."""
    config.update(q)
    pose = config.frame_pose("ee", "site")
    position = float(np.linalg.norm(target[:3, 3] - pose[:3, 3]))
    return max(
        position, float(np.linalg.norm(qpik.se3.orientation_error(target[:3, :3], pose[:3, :3])))
    )


def within_limits(model: mujoco.MjModel, q: np.ndarray) -> bool:
    return bool(
        np.all(q >= model.jnt_range[:, 0] - 1e-9) and np.all(q <= model.jnt_range[:, 1] + 1e-9)
    )


def qpik_defaults_solver(
    model: mujoco.MjModel, seed_q: np.ndarray
) -> Callable[[np.ndarray, int], np.ndarray]:
    """``qpik.solve`` with its defaults: only the limits, tolerance, budget and seed given."""
    task = qpik.PoseTask("ee", "site")
    limits = [qpik.JointPositionLimit(model)]
    config = qpik.Configuration(model)

    def run(target: np.ndarray, index: int) -> np.ndarray:
        config.update(seed_q)
        task.set_target(target)
        return qpik.solve(config, [task], limits=limits, tol=TOL, max_time=BUDGET, seed=index).q

    return run


def tracik_solver(name: str, seed_q: np.ndarray) -> Callable[[np.ndarray, int], np.ndarray]:
    import pytracik

    urdf = (ROBOTS_DIR / f"{name}.urdf").read_text()
    solver = pytracik.TRAC_IK(ROBOTS[name], "ee", urdf, BUDGET, TOL, pytracik.SolveType.Speed)

    def run(target: np.ndarray, index: int) -> np.ndarray:
        quaternion = np.empty(4)
        mujoco.mju_mat2Quat(quaternion, target[:3, :3].flatten())
        w, x, y, z = quaternion
        answer = pytracik.ik(solver, seed_q, *target[:3, 3], x, y, z, w)
        return np.asarray(answer[1:]) if answer[0] >= 0 else seed_q

    return run


def mink_solver(
    model: mujoco.MjModel, seed_q: np.ndarray
) -> Callable[[np.ndarray, int], np.ndarray]:
    config = mink.Configuration(model)
    task = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=1.0)
    limits = [mink.ConfigurationLimit(model)]

    def run(target: np.ndarray, index: int) -> np.ndarray:
        config.update(seed_q)
        task.set_target(mink.SE3.from_matrix(target))
        deadline = time.perf_counter() + BUDGET
        while time.perf_counter() < deadline:
            error = task.compute_error(config)
            if np.linalg.norm(error[:3]) <= TOL and np.linalg.norm(error[3:]) <= TOL:
                break
            velocity = mink.solve_ik(config, [task], 1.0, "daqp", damping=1e-6, limits=limits)
            config.integrate_inplace(velocity, 1.0)
        return config.q.copy()

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 targets per robot")
    parser.add_argument("--targets", type=int, default=None, help="targets per robot")
    add_out_option(parser)
    args = parser.parse_args()
    count = args.targets or (200 if args.quick else 10_000)
    with written(__file__, args.out, full=not args.quick and args.targets is None) as say:
        say(
            f"{count} random reachable targets per robot, tol {TOL:g}, "
            f"budget {BUDGET * 1e3:g} ms; {machine()}"
        )
        say()
        say("| robot | solver | solved | mean time [ms] | time / TRAC-IK |")
        say("|---|---|---:|---:|---:|")
        for name in ROBOTS:
            model = qpik.load_robot(name)
            check = qpik.Configuration(model)
            rng = np.random.default_rng(0)
            samples = [random_configuration(model, rng) for _ in range(count)]
            targets = []
            for q in samples:
                check.update(q)
                targets.append(check.frame_pose("ee", "site"))
            seed_q = model.jnt_range.mean(axis=1)
            solvers = {
                "qpik.solve": qpik_defaults_solver(model, seed_q),
                "TRAC-IK": tracik_solver(name, seed_q),
                "mink loop": mink_solver(model, seed_q),
            }
            rows = {}
            for label, run in solvers.items():
                solved, elapsed = 0, 0.0
                for index, target in enumerate(targets):
                    start = time.perf_counter()
                    q = run(target, index)
                    elapsed += time.perf_counter() - start
                    progress(f"{name} {label}", index + 1, count)
                    solved += pose_error(check, q, target) <= TOL and within_limits(model, q)
                rows[label] = (solved / count, elapsed / count)
            reference = rows["TRAC-IK"][1]
            for label, (rate, mean) in rows.items():
                say(
                    f"| {name} | {label} | {rate * 100:.2f} % | {mean * 1e3:.3f} "
                    f"| {mean / reference:.2f} |"
                )


if __name__ == "__main__":
    main()
