"""step() computes one differential-IK step; solve() iterates steps to convergence."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import mujoco
import numpy as np

from . import methods
from ._validate import positive
from .compiled import compiled_solve, compiled_step
from .compiled import trust_region as compiled_trust_region
from .configuration import Configuration
from .damping import AdaptiveDamping, resolve_damping
from .exceptions import InvalidParameter, NoSolutionFound
from .limits.limit import Limit, scalar_joints
from .problem import Problem, build_problem
from .tasks.base_heading import BaseHeadingTask
from .tasks.pose import PoseTask
from .tasks.task import Task

Method = Literal["qp", "dls", "pinv", "transpose"]

SMALLEST_DT = 1e-9
"""Shortest timestep [s]: below it speeds ``dq / dt`` overflow."""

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


@dataclass(eq=False, slots=True)
class StepResult:
    """What one step computed.

    Attributes:
        dq: Displacement ``(nv,)`` to integrate, e.g. with :meth:`Configuration.integrate`.
        dt: The timestep [s].
        method: The method used.
        solver: The QP backend, or None for the unconstrained methods.
        status: "optimal" for the QP, "closed form" for the others.
        task_errors: Each task's unweighted error before the step, in the order given.
        limits_ignored: True for the unconstrained methods, which never see the limits.
        problem: The assembled :class:`Problem`.
        limits: The limits given to the step.
        model: The model stepped.
    """

    dq: np.ndarray
    dt: float
    method: str
    solver: str | None
    status: str
    task_errors: tuple[np.ndarray, ...]
    limits_ignored: bool
    problem: Problem
    limits: Sequence[Limit]
    model: mujoco.MjModel
    _active: tuple[ActiveLimit, ...] | None = field(default=None, init=False, repr=False)

    @property
    def velocity(self) -> np.ndarray:
        """``dq / dt`` ``(nv,)`` [rad/s or m/s]."""
        return self.dq / self.dt

    @property
    def active(self) -> tuple[ActiveLimit, ...]:
        """The bounds that bind at the solution: the step stops at the bound and the tasks
        push against it (the objective's gradient points out of the box there). Always empty
        when the limits were ignored. Worked out on first access."""
        if self._active is None:
            self._active = (
                ()
                if self.limits_ignored
                else _active_limits(self.model, self.problem, self.limits, self.dq)
            )
        return self._active


class SolveResult(NamedTuple):
    """What :func:`solve` found.

    Attributes:
        q: Final configuration ``(nq,)``.
        converged: Whether every pose task (and base heading task) met its tolerances.
        iterations: Steps taken by the returned attempt.
        error_history: ``(iterations + 1, 2)``: the largest position error [m] and orientation
            error [rad] over the pose tasks (and base heading tasks), before each step and after
            the last.
        trajectory: ``(iterations + 1, nq)`` configurations visited, the start first.
        displacements: ``(iterations, nv)`` the steps ``dq`` taken.
        steps: The :class:`StepResult` of each step, with its problem and binding limits.
        step_times: ``(iterations,)`` wall time of each :func:`step` call [s].
        attempts: Attempts made: the first and its restarts.
        total_iterations: Steps taken by all attempts together (at most ``max_iters``).

    The arrays and ``steps`` hold the returned (best) attempt.
    """

    q: np.ndarray
    converged: bool
    iterations: int
    error_history: np.ndarray
    trajectory: np.ndarray
    displacements: np.ndarray
    steps: tuple[StepResult, ...]
    step_times: np.ndarray
    attempts: int = 1
    total_iterations: int = 0


def step(
    config: Configuration,
    tasks: Sequence[Task],
    dt: float,
    limits: Sequence[Limit] = (),
    damping: float | Literal["adaptive"] | AdaptiveDamping = 1e-2,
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
        damping: :math:`\lambda \ge 0`, used by "qp" and "dls"; or "adaptive" (an
            :class:`AdaptiveDamping` with its defaults), or an :class:`AdaptiveDamping`, which
            raises :math:`\lambda` near singularities. ``result.problem.damping`` is the λ used.
        method: "qp", "dls", "pinv" or "transpose".
        solver: QP backend for "qp", by its qpsolvers name.
        gamma: Step length of "transpose"; None picks the best one along :math:`A^\top b`.

    Raises:
        InvalidParameter: for a bad dt, damping, method, solver, task or limit.
        NoSolutionFound: if the QP backend finds no solution.
    """
    # --- compiled core (qpik.compiled): built-in tasks and limits, "qp" with "daqp" ---
    compiled = compiled_step(config, tasks, limits, dt, damping, method, solver)
    if compiled is not None:
        return StepResult(
            dq=compiled.dq,
            dt=compiled.dt,
            method=method,
            solver=solver,
            status="optimal",
            task_errors=compiled.task_errors,
            limits_ignored=False,
            problem=compiled.problem,
            limits=limits,
            model=config.model,
        )
    # --- end of the compiled core's hook ---
    dt = positive(dt, "dt")
    if dt < SMALLEST_DT:
        raise InvalidParameter(f"dt must be >= {SMALLEST_DT:g} s, got {dt}")
    resolved = resolve_damping(damping)
    if method not in methods.METHODS:
        raise InvalidParameter(f"method must be one of {methods.METHODS}, got {method!r}")
    _check_items(tasks, Task, "tasks")
    _check_items(limits, Limit, "limits")
    problem, errors = build_problem(config, tasks, limits, dt, resolved)
    if method == "qp":
        dq = methods.qp(problem, solver)
    else:
        if method == "dls":
            dq = methods.dls(problem)
        elif method == "pinv":
            dq = methods.pinv(problem)
        else:
            dq = methods.transpose(problem, None if gamma is None else positive(gamma, "gamma"))
        if not np.all(np.isfinite(dq)):
            raise NoSolutionFound(problem, method, "non-finite step")
    return StepResult(
        dq=dq,
        dt=dt,
        method=method,
        solver=solver if method == "qp" else None,
        status="optimal" if method == "qp" else "closed form",
        task_errors=errors,
        limits_ignored=method != "qp",
        problem=problem,
        limits=limits,
        model=config.model,
    )


def solve(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit] = (),
    dt: float = 0.01,
    damping: float | Literal["adaptive"] | AdaptiveDamping = 1e-2,
    method: Method = "qp",
    solver: str = "daqp",
    tol: float = 1e-5,
    position_tol: float | None = None,
    orientation_tol: float | None = None,
    max_iters: int = 1000,
    max_time: float | None = None,
    restarts: int = 0,
    seed: int | None = None,
    max_step: float | None = None,
    gamma: float | None = None,
) -> SolveResult:
    """Iterate :func:`step` and :meth:`Configuration.integrate` until the pose tasks converge.

    The first attempt starts from ``config``; each restart from a configuration drawn
    uniformly inside the joint ranges by ``np.random.default_rng(seed)``. With restarts, an
    attempt that stalls (its error, relative to the tolerance, falls by less than a factor
    :data:`STALL_FACTOR` over :data:`STALL_ITERS` steps) gives way to the next one. The best
    attempt is returned, with ``converged=False`` when none met the tolerances; ``config``
    ends at its configuration. Under the QP with a :class:`JointPositionLimit`, every
    configuration visited, and so the one returned, is within the joint ranges.

    Args:
        tol: Tolerance on the position [m] and orientation [rad] errors of every pose task.
        position_tol: Position tolerance [m], overriding ``tol``.
        orientation_tol: Orientation tolerance [rad], overriding ``tol``.
        max_iters: Most steps to take in all attempts together.
        max_time: Wall-time budget [s] for all attempts together, or None. Results then
            depend on the machine's speed; with ``max_iters`` alone they are repeatable.
        restarts: Most restarts from random configurations after the first attempt.
        seed: Seed of the random restarts.
        max_step: A trust region: at most this much [rad or m] per hinge and slide joint and
            step, on top of ``limits`` (a :class:`JointVelocityLimit` of ``max_step / dt``).
            Full Newton steps from far seeds wander into joint-limit traps; 0.5 rad suits
            arms solving for far targets.

    The other arguments are those of :func:`step`. Convergence is judged on the
    :class:`PoseTask` s among ``tasks``, on the parts they weigh (a position-only task has no
    orientation error), and on the heading error of the :class:`BaseHeadingTask` s, as an
    orientation error; other tasks shape the path but are not goals.
    """
    goals = [task for task in tasks if isinstance(task, PoseTask | BaseHeadingTask)]
    if not any(isinstance(task, PoseTask) for task in goals):
        raise InvalidParameter("solve needs at least one PoseTask to judge convergence")
    tolerance = (
        positive(tol if position_tol is None else position_tol, "position_tol"),
        positive(tol if orientation_tol is None else orientation_tol, "orientation_tol"),
    )
    for name, count in (("max_iters", max_iters), ("restarts", restarts)):
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise InvalidParameter(f"{name} must be an int >= 0, got {count!r}")
    if max_step is not None:
        trust = compiled_trust_region(  # one object per (model, speed): the plan is kept
            config.model, positive(max_step, "max_step") / positive(dt, "dt")
        )
        limits = [*limits, trust]
    deadline = np.inf if max_time is None else time.perf_counter() + positive(max_time, "max_time")
    # --- compiled core (qpik.compiled): built-in tasks and limits, "qp" with "daqp" ---
    found = compiled_solve(
        config,
        tasks,
        limits,
        dt,
        damping,
        tolerance,
        max_iters,
        deadline,
        restarts,
        seed,
        method,
        solver,
    )
    if found is not None:
        return SolveResult(
            q=found.q,
            converged=found.converged,
            iterations=found.iterations,
            error_history=found.error_history,
            trajectory=found.trajectory,
            displacements=found.displacements,
            steps=found.steps.as_results(  # type: ignore[arg-type]
                lambda s: StepResult(
                    s.dq,
                    s.dt,
                    method,
                    solver,
                    "optimal",
                    s.task_errors,
                    False,
                    s.problem,
                    limits,
                    config.model,
                )
            ),
            step_times=found.step_times,
            attempts=found.attempts,
            total_iterations=found.total_iterations,
        )
    # --- end of the compiled core's hook ---
    rng = np.random.default_rng(seed)
    best: _Attempt | None = None
    budget = max_iters
    for attempt in range(restarts + 1):
        if attempt:
            config.update(random_configuration(config.model, rng))
        run = _attempt(
            config,
            tasks,
            limits,
            goals,
            tolerance,
            budget,
            deadline,
            restarts > attempt,
            (dt, damping, method, solver, gamma),
        )
        budget -= len(run.steps)
        if best is None or run.score < best.score:
            best = run
        if best.score <= 1.0 or budget <= 0 or time.perf_counter() >= deadline:
            break
    assert best is not None
    config.update(best.trajectory[-1])
    return SolveResult(
        q=config.q,
        converged=best.score <= 1.0,
        iterations=len(best.steps),
        error_history=np.array(best.history),
        trajectory=np.array(best.trajectory),
        displacements=np.array([s.dq for s in best.steps]).reshape(-1, config.model.nv),
        steps=tuple(best.steps),
        step_times=np.array(best.times),
        attempts=attempt + 1,
        total_iterations=max_iters - budget,
    )


STALL_ITERS = 20
"""Window [steps] over which a restartable attempt must make progress."""

STALL_FACTOR = 2.0
"""Least factor by which its error must fall over :data:`STALL_ITERS` steps."""


class _Attempt(NamedTuple):
    score: float
    history: list[tuple[float, float]]
    trajectory: list[np.ndarray]
    steps: list[StepResult]
    times: list[float]


def _attempt(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    goals: list[PoseTask | BaseHeadingTask],
    tolerance: tuple[float, float],
    budget: int,
    deadline: float,
    may_stall: bool,
    options: tuple[float, object, Method, str, float | None],
) -> _Attempt:
    """Descend from ``config`` until converged, out of budget or time, or stalled."""
    dt, damping, method, solver, gamma = options
    history = [goal_errors(config, goals)]
    position_tol, orientation_tol = tolerance

    def score(errors: tuple[float, float]) -> float:
        return max(errors[0] / position_tol, errors[1] / orientation_tol)

    trajectory = [config.q]
    steps: list[StepResult] = []
    times: list[float] = []
    scores = [score(history[-1])]
    while scores[-1] > 1.0 and len(steps) < budget and time.perf_counter() < deadline:
        if may_stall and len(scores) > STALL_ITERS:
            if scores[-1] * STALL_FACTOR > scores[-1 - STALL_ITERS]:
                break
        start = time.perf_counter()
        result = step(config, tasks, dt, limits, damping, method, solver, gamma)  # type: ignore[arg-type]
        times.append(time.perf_counter() - start)
        config.integrate(result.dq)
        steps.append(result)
        history.append(goal_errors(config, goals))
        trajectory.append(config.q)
        scores.append(score(history[-1]))
    return _Attempt(scores[-1], history, trajectory, steps, times)


def random_configuration(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    """``model.qpos0`` with every limited hinge and slide joint drawn uniformly in its range."""
    q = model.qpos0.copy()
    for joint in scalar_joints(model):
        if model.jnt_limited[joint]:
            low, high = model.jnt_range[joint]
            q[model.jnt_qposadr[joint]] = rng.uniform(low, high)
    return q


def goal_errors(
    config: Configuration, goals: Sequence[PoseTask | BaseHeadingTask]
) -> tuple[float, float]:
    """Largest position [m] and orientation [rad] error over pose tasks, on the parts they weigh,
    and over the heading errors [rad] of base heading tasks."""
    position = orientation = 0.0
    for goal in goals:
        if isinstance(goal, BaseHeadingTask):
            orientation = max(orientation, abs(goal.polar(config).heading_error))
            continue
        ex, ey, ez, rx, ry, rz = goal.error(config).tolist()
        if goal.has_position:
            position = max(position, math.hypot(ex, ey, ez))
        if goal.has_orientation:
            orientation = max(orientation, math.hypot(rx, ry, rz))
    return position, orientation


def _check_items(items: Sequence[object], kind: type, name: str) -> None:
    if not isinstance(items, list | tuple) and (
        isinstance(items, str | bytes) or not isinstance(items, Sequence)
    ):
        raise InvalidParameter(f"{name} must be a list of {kind.__name__}s, got {items!r}")
    for item in items:
        if not isinstance(item, kind):
            raise InvalidParameter(f"{name} must hold {kind.__name__}s, got {item!r}")


def _active_limits(
    model: mujoco.MjModel, problem: Problem, limits: Sequence[Limit], dq: np.ndarray
) -> tuple[ActiveLimit, ...]:
    gradient = problem.hessian @ dq + problem.linear
    push = BOUND_TOLERANCE * max(1.0, float(np.abs(problem.linear).max(initial=0.0)))
    every_dof = np.arange(model.nv)
    active = []
    for limit, box in zip(limits, problem.bounds, strict=True):
        if box is None:
            continue
        dofs = every_dof[box.dofs]
        for side, own, final, pushing in (
            ("lower", box.lower, problem.lower[dofs], gradient[dofs] > push),
            ("upper", box.upper, problem.upper[dofs], gradient[dofs] < -push),
        ):
            at_bound = np.abs(dq[dofs] - final) <= BOUND_TOLERANCE * np.maximum(1.0, np.abs(final))
            for k in np.flatnonzero((own == final) & at_bound & pushing):
                active.append(
                    ActiveLimit(
                        joint=model.joint(model.dof_jntid[dofs[k]]).name,
                        side=side,  # type: ignore[arg-type]
                        limit=type(limit).__name__,
                        bound=float(final[k]),
                    )
                )
    return tuple(active)
