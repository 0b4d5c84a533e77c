"""Trial classes of the fuzz (stress.py) beyond broken arguments: each draws one case,
counts its outcome in ``outcomes`` and returns (silent wrong answers, non-finite values)."""

from __future__ import annotations

import copy
import pickle
from collections import Counter
from collections.abc import Callable

import mujoco
import numpy as np

import qpik
from qpik.limits.limit import Bounds, Equality, Inequality
from qpik.solve import random_configuration

Models = dict[str, mujoco.MjModel]
Trial = Callable[[np.random.Generator, Models, Counter[str], list[str]], tuple[int, int]]
ARMS = ("planar_2link", "panda", "ur5e")
ZERO_DOF = "<mujoco><worldbody><body><geom size='.1'/><site name='ee'/></body></worldbody></mujoco>"


def setup(
    rng: np.random.Generator, model: mujoco.MjModel, cost: float = 1.0
) -> tuple[qpik.Configuration, list[qpik.Task], list[qpik.Limit]]:
    """A random configuration, a reachable pose task and a posture, the joint limits (and the
    base's, for the mobile base)."""
    q = random_configuration(model, rng)
    limits: list[qpik.Limit] = [qpik.JointPositionLimit(model)]
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "base_x") >= 0:  # the mobile base
        q[:3] = rng.uniform(-2, 2, 3)
        limits += [qpik.JointVelocityLimit(model), qpik.DiffDriveBase(model, max_wheel_speed=10.0)]
    else:
        limits.append(qpik.JointVelocityLimit(model, rng.uniform(0.1, 3.0)))
    config = qpik.Configuration(model, q)
    task = qpik.PoseTask("ee", "site", cost, cost * rng.uniform(0, 1))
    target = config.frame_pose("ee")
    target[:3, 3] += rng.uniform(-0.5, 0.5, 3)
    task.set_target(target)
    return config, [task, qpik.PostureTask(model, cost * 1e-3)], limits


def sound(config: qpik.Configuration, result: qpik.StepResult, limits: list[qpik.Limit]) -> bool:
    """Whether an accepted step is finite, keeps every limit's bounds and rows at ``config``
    (to qpik's promise, 1e-9 in their units: :data:`qpik.qp.verification.FEASIBILITY_TOLERANCE`)
    and, integrated, leaves no joint further out of its range, not by one ulp."""
    if not np.isfinite(result.dq).all():
        return False
    if result.limits_ignored:
        return True
    q = config.q
    for limit in limits:
        if max(qpik.Limit.violation(limit, q, result.dq, result.dt).values()) > 1e-9:
            return False
    after = qpik.Configuration(config.model, q)
    after.integrate(result.dq)
    return all(
        limit.range_violation(after.q) <= limit.range_violation(q)
        for limit in limits
        if isinstance(limit, qpik.JointPositionLimit)
    )


def attempt(
    outcomes: Counter[str], kind: str, call: Callable[[], qpik.StepResult]
) -> qpik.StepResult | None:
    """Run ``call``, counting a refusal by its error's class (under ``kind``); the result or
    None."""
    try:
        return call()
    except qpik.QpikError as error:
        outcomes[f"{kind}: {type(error).__name__}"] += 1
    except Exception as error:  # counted: it must never happen
        outcomes[f"{kind}: not a QpikError: {type(error).__name__}"] += 1
    return None


def copies(
    rng: np.random.Generator, models: Models, outcomes: Counter[str], solvers: list[str]
) -> tuple[int, int]:
    model = models[ARMS[rng.integers(len(ARMS))]]
    config, tasks, limits = setup(rng, model)
    expected = qpik.step(config, tasks, 0.01, limits=limits)
    duplicate = copy.deepcopy if rng.random() < 0.5 else (lambda c: pickle.loads(pickle.dumps(c)))
    result = attempt(
        outcomes, "copies", lambda: qpik.step(duplicate(config), tasks, 0.01, limits=limits)
    )
    if result is None:
        return 0, 0
    outcomes["copies: step returned"] += 1
    return int(not np.array_equal(result.dq, expected.dq)), 0


def foreign(
    rng: np.random.Generator, models: Models, outcomes: Counter[str], solvers: list[str]
) -> tuple[int, int]:
    names = list(models)
    own, other = rng.choice(len(names), 2, replace=False)
    config, tasks, limits = setup(rng, models[names[own]])
    _, other_tasks, other_limits = setup(rng, models[names[other]])
    if rng.random() < 0.5:
        limits[rng.integers(len(limits))] = other_limits[rng.integers(len(other_limits))]
    else:
        tasks[1] = other_tasks[1]
    call = lambda: qpik.step(config, tasks, 0.01, limits=limits)  # noqa: E731
    if attempt(outcomes, "foreign", call) is None:
        return 0, 0
    outcomes["foreign: accepted"] += 1
    return 1, 0


class Malformed(qpik.Limit):
    """A custom limit returning one malformed value: NaN, wrong shapes or signs."""

    def __init__(self, rng: np.random.Generator, nv: int) -> None:
        super().__init__()
        nan_row = np.ones((1, nv))
        nan_row[0, 0] = np.nan
        self.choice = [
            ("bounds", Bounds(slice(0, 1), np.array([np.nan]), np.ones(1))),
            ("bounds", Bounds(slice(0, 2), -np.ones(3), np.ones(3))),
            ("bounds", Bounds(np.array([nv + 5]), -np.ones(1), np.ones(1))),
            ("bounds", Bounds(slice(0, 1), np.ones(1), np.ones(1))),
            ("equality", Equality(nan_row, np.zeros(1))),
            ("equality", Equality(np.ones((1, nv + 2)), np.zeros(1))),
            ("inequality", Inequality(np.ones((2, nv)), np.ones(1))),
            ("inequality", Inequality(np.ones((1, max(nv - 1, 0))), np.ones(1))),
            ("inequality", Inequality(np.ones((1, nv)), -np.ones(1))),
        ][rng.integers(9)]

    def bounds(self, config: qpik.Configuration, dt: float) -> Bounds | None:
        return self.choice[1] if self.choice[0] == "bounds" else None  # type: ignore[return-value]

    def equality(self, config: qpik.Configuration, dt: float) -> Equality | None:
        return self.choice[1] if self.choice[0] == "equality" else None  # type: ignore[return-value]

    def inequality(self, config: qpik.Configuration, dt: float) -> Inequality | None:
        return self.choice[1] if self.choice[0] == "inequality" else None  # type: ignore[return-value]


def malformed(
    rng: np.random.Generator, models: Models, outcomes: Counter[str], solvers: list[str]
) -> tuple[int, int]:
    model = models[ARMS[rng.integers(len(ARMS))]]
    config, tasks, limits = setup(rng, model)
    limits.append(Malformed(rng, model.nv))
    solver = solvers[rng.integers(len(solvers))]
    call = lambda: qpik.step(config, tasks, 0.01, limits=limits, solver=solver)  # noqa: E731
    if attempt(outcomes, "malformed", call) is None:
        return 0, 0
    outcomes["malformed: accepted"] += 1
    return 1, 0


def extreme(
    rng: np.random.Generator, models: Models, outcomes: Counter[str], solvers: list[str]
) -> tuple[int, int]:
    model = models[rng.choice(list(models))]
    config, tasks, limits = setup(rng, model, cost=10.0 ** rng.uniform(-6, 8))
    damping = 10.0 ** rng.uniform(-8, -1)
    solver = solvers[rng.integers(len(solvers))]
    call = lambda: qpik.step(config, tasks, 0.01, limits, damping=damping, solver=solver)  # noqa: E731
    result = attempt(outcomes, f"extreme ({solver})", call)
    if result is None:
        return 0, 0
    outcomes["extreme: step returned"] += 1
    return int(not sound(config, result, limits)), int(not np.isfinite(result.dq).all())


def zero_dof(
    rng: np.random.Generator, models: Models, outcomes: Counter[str], solvers: list[str]
) -> tuple[int, int]:
    model = models.setdefault("zero-DOF", mujoco.MjModel.from_xml_string(ZERO_DOF))
    config = qpik.Configuration(model)
    task = qpik.PoseTask("ee")
    task.set_target(np.eye(4))
    method = list(qpik.METHODS)[rng.integers(len(qpik.METHODS))]
    solver = solvers[rng.integers(len(solvers))]
    if rng.random() < 0.5:
        run = lambda: qpik.step(config, [task], 0.01, method=method, solver=solver)  # noqa: E731
        result = attempt(outcomes, "zero-DOF", run)
        if result is None:
            return 0, 0
        outcomes["zero-DOF: step returned"] += 1
        return int(result.dq.shape != (0,)), 0
    try:
        solved = qpik.solve(config, [task], method=method, solver=solver, max_iters=3)
    except qpik.QpikError as error:
        outcomes[f"zero-DOF: {type(error).__name__}"] += 1
        return 0, 0
    except Exception as error:  # counted: it must never happen
        outcomes[f"zero-DOF: not a QpikError: {type(error).__name__}"] += 1
        return 0, 0
    outcomes["zero-DOF: solve returned"] += 1
    return int(solved.q.shape != (0,)), 0


EXTRA_CLASSES: dict[str, Trial] = {
    "copies": copies,
    "foreign": foreign,
    "malformed": malformed,
    "extreme": extreme,
    "zero-DOF": zero_dof,
}
"""The trial classes beside broken arguments, by name."""
