"""step() computes one differential-IK step; solve() iterates steps to convergence."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

from . import methods
from ._validate import positive
from .configuration import Configuration
from .exceptions import InvalidParameter, NoSolutionFound
from .limits.limit import Limit
from .problem import Problem, build_problem
from .tasks.base_heading import BaseHeadingTask
from .tasks.pose import PoseTask
from .tasks.task import Task

Method = Literal["qp", "dls", "pinv", "transpose"]

BOUND_TOLERANCE = 1e-9
"""A degree of freedom within this distance [rad or m] of a bound counts as at the bound."""


class ActiveLimit(NamedTuple):
    """A bound that binds the step: the step stops there and the tasks push against it.

    Attributes:
        joint: Name of the joint.
        side: "lower" or "upper".
        limit: Class name of the limit that set the bound, e.g. "JointVelocityLimit".
        bound: The bound on the joint's step [rad or m].
    """

    joint: str
    side: Literal["lower", "upper"]
    limit: str
    bound: float


class StepResult(NamedTuple):
    """What one step computed.

    Attributes:
        dq: Displacement ``(nv,)`` to integrate, e.g. with :meth:`Configuration.integrate`.
        velocity: ``dq / dt`` ``(nv,)`` [rad/s or m/s].
        method: The method used.
        solver: The QP backend, or None for the unconstrained methods.
        status: "optimal" for the QP, "closed form" for the others.
        active: The bounds that bind at the solution (always empty when limits are ignored).
        task_errors: Each task's unweighted error before the step, in the order given.
        limits_ignored: True for the unconstrained methods, which never see the limits.
        problem: The assembled :class:`Problem`.
    """

    dq: np.ndarray
    velocity: np.ndarray
    method: str
    solver: str | None
    status: str
    active: tuple[ActiveLimit, ...]
    task_errors: tuple[np.ndarray, ...]
    limits_ignored: bool
    problem: Problem


class SolveResult(NamedTuple):
    """What :func:`solve` found.

    Attributes:
        q: Final configuration ``(nq,)``.
        converged: Whether every pose task (and base heading task) met its tolerances.
        iterations: Steps taken.
        error_history: ``(iterations + 1, 2)``: the largest position error [m] and orientation
            error [rad] over the pose tasks (and base heading tasks), before each step and after
            the last.
        trajectory: ``(iterations + 1, nq)`` configurations visited, the start first.
        displacements: ``(iterations, nv)`` the steps ``dq`` taken.
        step_times: ``(iterations,)`` wall time of each :func:`step` call [s].
    """

    q: np.ndarray
    converged: bool
    iterations: int
    error_history: np.ndarray
    trajectory: np.ndarray
    displacements: np.ndarray
    step_times: np.ndarray


def step(
    config: Configuration,
    tasks: Sequence[Task],
    dt: float,
    limits: Sequence[Limit] = (),
    damping: float = 1e-2,
    method: Method = "qp",
    solver: str = "daqp",
    gamma: float | None = None,
) -> StepResult:
    r"""Compute one differential-IK step from ``config``.

    Every method solves the same stacked tasks :math:`\tfrac12\|A\Delta q - b\|^2` (see
    :class:`Problem`): "qp" adds :math:`\tfrac12\lambda^2\|\Delta q\|^2` and the limits;
    "dls" is its closed form without limits, :math:`A^\top(AA^\top + \lambda^2 I)^{-1} b`;
    "pinv" is :math:`A^+ b`; "transpose" is :math:`\gamma A^\top b`.

    Args:
        config: The current configuration (not changed).
        tasks: Tasks to achieve, at least one.
        dt: Timestep [s], > 0; velocity limits allow :math:`v_{max}\,dt` per step.
        limits: Limits the "qp" method respects; the others ignore them and say so.
        damping: :math:`\lambda \ge 0`; used by "qp" and "dls".
        method: "qp", "dls", "pinv" or "transpose".
        solver: QP backend for "qp", by its qpsolvers name.
        gamma: Step length of "transpose"; None picks the best one along :math:`A^\top b`.

    Raises:
        InvalidParameter: for a bad dt, damping, method, solver, task or limit.
        NoSolutionFound: if the QP backend finds no solution.
    """
    dt = positive(dt, "dt")
    damping = positive(damping, "damping", allow_zero=True)
    if method not in methods.METHODS:
        raise InvalidParameter(f"method must be one of {methods.METHODS}, got {method!r}")
    _check_items(tasks, Task, "tasks")
    _check_items(limits, Limit, "limits")
    problem, errors = build_problem(config, tasks, limits, dt, damping)
    if method == "qp":
        dq = methods.qp(problem, solver)
        active = _active_limits(config, problem, limits, dq)
    else:
        if method == "dls":
            dq = methods.dls(problem)
        elif method == "pinv":
            dq = methods.pinv(problem)
        else:
            dq = methods.transpose(problem, None if gamma is None else positive(gamma, "gamma"))
        active = ()
        if not np.all(np.isfinite(dq)):
            raise NoSolutionFound(problem, method, "non-finite step")
    return StepResult(
        dq=dq,
        velocity=dq / dt,
        method=method,
        solver=solver if method == "qp" else None,
        status="optimal" if method == "qp" else "closed form",
        active=active,
        task_errors=errors,
        limits_ignored=method != "qp",
        problem=problem,
    )


def solve(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit] = (),
    dt: float = 0.01,
    damping: float = 1e-2,
    method: Method = "qp",
    solver: str = "daqp",
    tol: float = 1e-5,
    position_tol: float | None = None,
    orientation_tol: float | None = None,
    max_iters: int = 1000,
    gamma: float | None = None,
) -> SolveResult:
    """Iterate :func:`step` and :meth:`Configuration.integrate` until the pose tasks converge.

    ``config`` is moved along and ends at the returned configuration.

    Args:
        tol: Tolerance on the position [m] and orientation [rad] errors of every pose task.
        position_tol: Position tolerance [m], overriding ``tol``.
        orientation_tol: Orientation tolerance [rad], overriding ``tol``.
        max_iters: Most steps to take.

    The other arguments are those of :func:`step`. Convergence is judged on the
    :class:`PoseTask` s among ``tasks``, on the parts they weigh (a position-only task has no
    orientation error), and on the heading error of the :class:`BaseHeadingTask` s, as an
    orientation error; other tasks shape the path but are not goals.
    """
    goals = [task for task in tasks if isinstance(task, PoseTask | BaseHeadingTask)]
    if not any(isinstance(task, PoseTask) for task in goals):
        raise InvalidParameter("solve needs at least one PoseTask to judge convergence")
    tolerance = np.array(
        [
            positive(tol if position_tol is None else position_tol, "position_tol"),
            positive(tol if orientation_tol is None else orientation_tol, "orientation_tol"),
        ]
    )
    if isinstance(max_iters, bool) or not isinstance(max_iters, int) or max_iters < 0:
        raise InvalidParameter(f"max_iters must be an int >= 0, got {max_iters!r}")
    history = [goal_errors(config, goals)]
    trajectory = [config.q]
    displacements: list[np.ndarray] = []
    step_times: list[float] = []
    while not np.all(history[-1] <= tolerance) and len(step_times) < max_iters:
        start = time.perf_counter()
        result = step(config, tasks, dt, limits, damping, method, solver, gamma)
        step_times.append(time.perf_counter() - start)
        config.integrate(result.dq)
        displacements.append(result.dq)
        history.append(goal_errors(config, goals))
        trajectory.append(config.q)
    return SolveResult(
        q=config.q,
        converged=bool(np.all(history[-1] <= tolerance)),
        iterations=len(step_times),
        error_history=np.array(history),
        trajectory=np.array(trajectory),
        displacements=np.array(displacements).reshape(-1, config.model.nv),
        step_times=np.array(step_times),
    )


def goal_errors(config: Configuration, goals: Sequence[PoseTask | BaseHeadingTask]) -> np.ndarray:
    """Largest position [m] and orientation [rad] error over pose tasks, on the parts they weigh,
    and over the heading errors [rad] of base heading tasks."""
    worst = np.zeros(2)
    for goal in goals:
        if isinstance(goal, BaseHeadingTask):
            worst[1] = max(worst[1], abs(goal.polar(config).heading_error))
            continue
        error = goal.error(config)
        if np.any(goal.cost[:3] > 0.0):
            worst[0] = max(worst[0], float(np.linalg.norm(error[:3])))
        if goal.has_orientation:
            worst[1] = max(worst[1], float(np.linalg.norm(error[3:])))
    return worst


def _check_items(items: Sequence[object], kind: type, name: str) -> None:
    if isinstance(items, str | bytes) or not isinstance(items, Sequence):
        raise InvalidParameter(f"{name} must be a list of {kind.__name__}s, got {items!r}")
    for item in items:
        if not isinstance(item, kind):
            raise InvalidParameter(f"{name} must hold {kind.__name__}s, got {item!r}")


def _active_limits(
    config: Configuration, problem: Problem, limits: Sequence[Limit], dq: np.ndarray
) -> tuple[ActiveLimit, ...]:
    """Bounds that hold the step: at the bound, with the objective's gradient pushing into it."""
    gradient = problem.hessian @ dq + problem.linear
    push = BOUND_TOLERANCE * max(1.0, float(np.abs(problem.linear).max(initial=0.0)))
    model = config.model
    active = []
    for side, bound, source, pushing in (
        ("lower", problem.lower, problem.lower_limit, gradient > push),
        ("upper", problem.upper, problem.upper_limit, gradient < -push),
    ):
        at_bound = np.abs(dq - bound) <= BOUND_TOLERANCE * np.maximum(1.0, np.abs(bound))
        for dof in np.flatnonzero(at_bound & pushing & (source >= 0)):
            active.append(
                ActiveLimit(
                    joint=model.joint(model.dof_jntid[dof]).name,
                    side=side,  # type: ignore[arg-type]
                    limit=type(limits[source[dof]]).__name__,
                    bound=float(bound[dof]),
                )
            )
    return tuple(active)
