"""The soak and the fuzz of the public API: the tests run them short (test_reliability.py), the
benchmarks ``benchmarks/soak.py`` and ``benchmarks/reliability.py`` at full length.

Soak: every 100 steps the target jumps to the pose of a random configuration, one time in four
pushed out of reach; in between it drifts. After every step the configuration must be inside
its joint ranges (to 1e-9) and the step within its speed limits (to 1e-9), with no NaN or
infinity; the resident memory is read after a warm-up and at the end.

Fuzz: half the trials ("arguments") build a pose task, a posture task, joint position and speed
limits and one step on a bundled robot, from a random configuration (inside or outside the
joint ranges), with every argument valid or, in most trials, one argument replaced by junk
(NaN, infinity, wrong shapes and types, negative or out-of-range numbers, skewed rotations).
The others draw one of these classes (``trials.py``): "copies" (a deep copy or pickle of the
configuration must step as the original), "foreign" (a task or limit of another robot, to be
refused), "malformed" (a custom limit returning NaN or arrays of the wrong shape, to be
refused), "extreme" (costs 1e-6 to 1e8, damping down to 1e-8, on the arms and the mobile
base), "zero-DOF" (a model without joints). An accepted call must return a finite step inside
its bounds and rows that keeps the configuration within its ranges (or brings it no further
out); a refused one must raise a ``qpik.QpikError`` subclass.
"""

from __future__ import annotations

import os
import time
import warnings
from collections import Counter
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from trials import EXTRA_CLASSES

import qpik
from qpik.qp.backends import TUNED, installed_solvers
from qpik.qp.methods import METHODS
from qpik.solve import random_configuration

DT = 0.01


class SoakReport(NamedTuple):
    robot: str
    steps: int
    position_violation: float
    velocity_violation: float
    non_finite: int
    rss_start_mb: float
    rss_end_mb: float
    seconds: float


def resident_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc)."""
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def soak(
    robot: str, steps: int, seed: int = 0, progress: Callable[[int], None] | None = None
) -> SoakReport:
    """``steps`` steps of ``robot``; ``progress(done)`` is called after each."""
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(seed)
    config = qpik.Configuration(model)
    probe = qpik.Configuration(model)
    sites = [model.site(i).name for i in range(model.nsite)]
    tasks: list[qpik.Task] = [qpik.PoseTask(site, "site") for site in sites]
    tasks.append(qpik.PostureTask(model, cost=1e-2))
    position, velocity = qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)
    limits = [position, velocity]
    worst_position = worst_velocity = 0.0
    non_finite = 0
    rss_start = 0.0
    start = time.perf_counter()
    for k in range(steps):
        if k % 100 == 0:
            probe.update(random_configuration(model, rng))
            stretch = 2.0 if rng.random() < 0.25 else 1.0
            goals = []
            for site in sites:
                pose = probe.frame_pose(site, "site")
                pose[:3, 3] *= stretch
                goals.append(pose)
        for task, goal in zip(tasks, goals, strict=False):
            goal[:3, 3] += rng.normal(scale=1e-3, size=3)
            task.set_target(goal)  # type: ignore[attr-defined]
        result = qpik.step(config, tasks, DT, limits=limits)
        non_finite += int(not np.isfinite(result.dq).all())
        worst_velocity = max(worst_velocity, velocity.speed_violation(result.dq, DT))
        config.integrate(result.dq)
        worst_position = max(worst_position, position.range_violation(config.q))
        if k == min(1000, steps // 2):
            rss_start = resident_mb()
        if progress is not None:
            progress(k + 1)
    return SoakReport(
        robot,
        steps,
        worst_position,
        worst_velocity,
        non_finite,
        rss_start,
        resident_mb(),
        time.perf_counter() - start,
    )


ROBOTS = ("planar_2link", "panda", "ur5e")
SOLVERS = [s for s in TUNED if s in installed_solvers()]
ARGUMENTS = (
    "q",
    "target",
    "position_cost",
    "orientation_cost",
    "gain",
    "posture_cost",
    "damping",
    "dt",
    "max_velocity",
    "position_gain",
)


class Report(NamedTuple):
    trials: int
    outcomes: Counter[str]
    broken: Counter[str]
    violations: int
    non_finite: int


def junk(rng: np.random.Generator, size: int) -> object:
    choices: list[object] = [
        None,
        "fast",
        float("nan"),
        float("inf"),
        -1.0,
        0.0,
        2.5,
        [],
        np.zeros((2, 2)),
        np.full(size, np.nan),
        np.full(size + 1, 0.5),
        -np.ones(size),
        True,
        object(),
        1e300,
    ]
    return choices[rng.integers(len(choices))]


def valid(name: str, rng: np.random.Generator, model: object) -> object:
    if name == "q":
        return model.qpos0 + rng.uniform(-4, 4, model.nq) * rng.uniform(0, 2)  # type: ignore[attr-defined]
    if name == "target":
        pose = np.eye(4)
        quaternion = rng.normal(size=4)
        matrix = np.empty(9)
        qpik.se3.mujoco.mju_quat2Mat(matrix, quaternion / np.linalg.norm(quaternion))
        pose[:3, :3] = matrix.reshape(3, 3)
        pose[:3, 3] = rng.uniform(-3, 3, 3)
        return pose
    if name in ("gain", "position_gain"):
        return rng.uniform(0.01, 1.0)
    if name == "dt":
        return rng.uniform(1e-4, 0.5)
    if name == "damping":
        return "adaptive" if rng.random() < 0.2 else rng.uniform(1e-4, 1.0)
    if name == "max_velocity":
        return None if rng.random() < 0.5 else rng.uniform(0.0, 5.0)
    return rng.uniform(0.0, 5.0)


def broken_value(name: str, rng: np.random.Generator, model: object) -> object:
    if name == "target" and rng.random() < 0.5:
        skewed = np.asarray(valid("target", rng, model))
        skewed[:3, :3] *= rng.uniform(0.5, 1.5, 3)
        return skewed
    return junk(rng, {"q": model.nq, "target": 4}.get(name, 3))  # type: ignore[attr-defined]


def trial(
    rng: np.random.Generator, models: dict[str, object], outcomes: Counter[str]
) -> tuple[int, int, str]:
    name = ROBOTS[rng.integers(len(ROBOTS))]
    model = models[name]
    broken = ARGUMENTS[rng.integers(len(ARGUMENTS))] if rng.random() < 0.7 else "none"
    value = {
        key: broken_value(key, rng, model) if key == broken else valid(key, rng, model)
        for key in ARGUMENTS
    }
    method = list(METHODS)[rng.integers(len(METHODS))]
    solver = SOLVERS[rng.integers(len(SOLVERS))]
    try:
        with warnings.catch_warnings():  # the fuzz starts outside the ranges on purpose
            warnings.simplefilter("ignore", qpik.OutsideJointRange)
            config = qpik.Configuration(model, value["q"])  # type: ignore[arg-type]
        task = qpik.PoseTask(
            "ee",
            "site",
            value["position_cost"],
            value["orientation_cost"],
            value["gain"],  # type: ignore[arg-type]
        )
        task.set_target(value["target"])  # type: ignore[arg-type]
        posture = qpik.PostureTask(model, value["posture_cost"])  # type: ignore[arg-type]
        position = qpik.JointPositionLimit(model, value["position_gain"])  # type: ignore[arg-type]
        velocity = qpik.JointVelocityLimit(model, value["max_velocity"])  # type: ignore[arg-type]
        result = qpik.step(
            config,
            [task, posture],
            value["dt"],
            limits=[position, velocity],  # type: ignore[arg-type]
            damping=value["damping"],
            method=method,
            solver=solver,  # type: ignore[arg-type]
        )
    except qpik.QpikError as error:
        refused = "valid input refused: " if broken == "none" else ""
        outcomes[f"{refused}{type(error).__name__}"] += 1
        return 0, 0, broken
    except Exception as error:  # counted: it must never happen
        outcomes[f"not a QpikError: {type(error).__name__}"] += 1
        return 0, 0, broken
    outcomes["finite step returned"] += 1
    if not np.isfinite(result.dq).all():
        return 0, 1, broken
    violated = False
    if method == "qp":
        before = position.range_violation(config.q)
        violated = velocity.speed_violation(result.dq, result.dt) > 1e-9
        config.integrate(result.dq)
        violated |= position.range_violation(config.q) > before + 1e-9
    return int(violated), 0, broken


def fuzz(trials: int, seed: int = 0, progress: Callable[[int], None] | None = None) -> Report:
    """``trials`` random trials; ``progress(done)`` is called after each."""
    rng = np.random.default_rng(seed)
    models = {name: qpik.load_robot(name) for name in (*ROBOTS, "diffdrive_arm")}
    outcomes: Counter[str] = Counter()
    broken: Counter[str] = Counter()
    violations = non_finite = 0
    classes = list(EXTRA_CLASSES)
    for _ in range(trials):
        if rng.random() < 0.5:
            violated, bad, which = trial(rng, models, outcomes)
        else:
            which = classes[rng.integers(len(classes))]
            violated, bad = EXTRA_CLASSES[which](rng, models, outcomes, SOLVERS)
        violations += violated
        non_finite += bad
        broken[which] += 1
        if progress is not None:
            progress(sum(broken.values()))
    return Report(trials, outcomes, broken, violations, non_finite)
