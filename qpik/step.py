"""step(): one differential-IK step, its result, and the limits that bound it."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Literal, NamedTuple, Protocol

import mujoco
import numpy as np

from ._util.compatibility import check_same_model
from ._util.validate import SMALLEST_DT, positive
from .compiled import CompiledStep, compiled_step
from .configuration import Configuration
from .exceptions import InvalidParameter, NoSolutionFound
from .limits.limit import Limit
from .qp.backends import check_solver
from .qp.damping import AdaptiveDamping, resolve_damping
from .qp.methods import METHODS
from .qp.problem import Problem, build_problem, relaxed
from .qp.types import Solution, StepOptions, StepRecord
from .tasks.task import Task

Method = Literal["qp", "dls", "pinv", "transpose", "nullspace"]

BOUND_TOLERANCE = 1e-9
"""A degree of freedom within this distance [rad or m] of a bound counts as at the bound, and a
multiplier below this (relative to the objective's gradient) counts as zero."""


class ActiveLimit(NamedTuple):
    """A bound or row that binds the step: its Lagrange multiplier is not zero, so the tasks
    push against it.

    Attributes:
        label: The joint of a bound, or the row's label (:attr:`Equality.labels`).
        side: "lower" or "upper" for a bound, "equality" or "inequality" for a row.
        limit: :attr:`Limit.name` of the limit that set it, e.g. "JointVelocityLimit".
        bound: The bound on the joint's step [rad or m], or the row's right-hand side.
        multiplier: The QP's multiplier (> 0 pushes toward more, or up against an upper bound or
            an inequality row; < 0 against a lower bound).
        relaxed: Whether the row is a restoring row relaxed to "no further out" because the QP
            had no solution with it (:attr:`StepResult.relaxed`): its ``bound`` is then 0, not
            what the limit asked; ``str()`` says "relaxed".
    """

    label: str
    side: Literal["lower", "upper", "equality", "inequality"]
    limit: str
    bound: float
    multiplier: float
    relaxed: bool = False

    def __str__(self) -> str:
        return f"{self.label} {self.side} ({self.limit}{', relaxed' if self.relaxed else ''})"


class Computed(Protocol):
    """What a step computed besides its displacement: its problem and the method's solution."""

    @property
    def problem(self) -> Problem: ...

    @property
    def solution(self) -> Solution: ...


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
        model: The model stepped.
        relaxed: The (limit name, row label) of each restoring row
            (:attr:`qpik.Inequality.restoring`) relaxed to "no further out" (its vector set to
            0) because with it the QP had no solution; empty when none was. The
            :attr:`problem` and the binding report (:attr:`active`) are then the relaxed QP's.

    The assembled :attr:`problem` and the method's :attr:`solution` come from the step's
    ``computed`` record: the Python path's, or the compiled core's, which builds them on first
    access.
    """

    dq: np.ndarray
    dt: float
    method: str
    solver: str | None
    status: str
    task_errors: tuple[np.ndarray, ...]
    limits_ignored: bool
    model: mujoco.MjModel
    computed: Computed = field(repr=False)
    relaxed: tuple[tuple[str, str], ...] = ()
    _active: tuple[ActiveLimit, ...] | None = field(default=None, init=False, repr=False)

    @property
    def problem(self) -> Problem:
        """The assembled :class:`Problem`."""
        return self.computed.problem

    @property
    def solution(self) -> Solution:
        """The method's :class:`Solution`, with the QP's multipliers."""
        return self.computed.solution

    @property
    def velocity(self) -> np.ndarray:
        """``dq / dt`` ``(nv,)`` [rad/s or m/s]."""
        return self.dq / self.dt

    @property
    def active(self) -> tuple[ActiveLimit, ...]:
        """Every bound and row that binds at the solution, from the QP's multipliers, named by
        limit and joint or row label. Always empty when the limits were ignored. Worked out on
        first access."""
        if self._active is None:
            self._active = (
                ()
                if self.limits_ignored
                else binding(self.model, self.problem, self.solution, self.relaxed)
            )
        return self._active


def step(
    config: Configuration,
    tasks: Sequence[Task],
    dt: float,
    limits: Sequence[Limit] = (),
    *,
    damping: float | Literal["adaptive"] | AdaptiveDamping = 1e-2,
    method: Method = "qp",
    solver: str = "daqp",
    gamma: float | None = None,
) -> StepResult:
    r"""Compute one differential-IK step from ``config``.

    ``config``, ``tasks``, ``dt`` and ``limits`` may be passed by position, the rest by keyword
    only (as in :func:`solve`, whose ``dt`` has a default and so comes after ``limits``).

    Every method solves the same stacked tasks :math:`\tfrac12\|A\Delta q - b\|^2` (see
    :class:`Problem`): "qp" adds :math:`\tfrac12\lambda^2\|\Delta q\|^2` and the limits;
    "dls" is its closed form without limits, :math:`A^\top(AA^\top + \lambda^2 I)^{-1} b`;
    "pinv" is :math:`A^+ b`; "transpose" is :math:`\gamma A^\top b`.

    Threads may share tasks and limits (a step only reads them); each steps its own
    :class:`Configuration`, which holds MuJoCo data and must not be shared while stepping.

    Args:
        config: The current configuration (not changed).
        tasks: Tasks to achieve, at least one.
        dt: Timestep [s], > 0; velocity limits allow :math:`v_{max}\,dt` per step.
        limits: Limits the "qp" method respects; the others ignore them and say so.
        damping: :math:`\lambda \ge 0`, used by "qp" and "dls"; or "adaptive" (an
            :class:`AdaptiveDamping` with its defaults), or an :class:`AdaptiveDamping`, which
            raises :math:`\lambda` near singularities. ``result.problem.damping`` is the λ used.
        method: "qp", "dls", "pinv" or "transpose" (:data:`qpik.qp.methods.METHODS`).
        solver: QP backend for "qp", by its qpsolvers name.
        gamma: Step length of "transpose"; None picks the best one along :math:`A^\top b`.

    Raises:
        InvalidParameter: for a bad dt, damping, method, solver, task or limit, or a task or
            limit of another model than ``config``'s (:func:`qpik._util.compatibility.signature`).
        InvalidShape, NonFiniteValue: if a custom task or limit returns arrays of the wrong
            shape, NaN, or bounds and rows that forbid no motion (:mod:`qpik.qp.protocol`).
        NoSolutionFound: if the QP backend finds no solution.
    """
    compiled = compiled_step(config, tasks, limits, dt, damping, method, solver)
    if compiled is not None:
        return compiled_result(config, compiled, method, solver)
    options = step_options(dt, damping, method, solver, gamma)
    check_configuration(config)
    check_items(tasks, Task, "tasks")
    check_items(limits, Limit, "limits")
    return step_with(config, tasks, limits, options)


def compiled_result(
    config: Configuration, compiled: CompiledStep, method: str, solver: str
) -> StepResult:
    """The :class:`StepResult` of a step the compiled core took."""
    return StepResult(
        compiled.dq,
        compiled.dt,
        method,
        solver,
        "optimal",
        compiled.task_errors,
        False,
        config.model,
        compiled,
    )


def step_options(
    dt: float,
    damping: float | Literal["adaptive"] | AdaptiveDamping,
    method: str,
    solver: str,
    gamma: float | None,
) -> StepOptions:
    """Check the arguments of :func:`step` that do not change from step to step.

    Raises:
        InvalidParameter: for a bad dt, damping, method or gamma.
    """
    dt = positive(dt, "dt")
    if dt < SMALLEST_DT:
        raise InvalidParameter(f"dt must be >= {SMALLEST_DT:g} s, got {dt}")
    if not isinstance(method, str) or method not in METHODS:
        raise InvalidParameter(f"method must be one of {tuple(METHODS)}, got {method!r}")
    if METHODS[method].sees_limits:
        check_solver(solver)
    return StepOptions(
        dt,
        resolve_damping(damping),
        method,
        solver,
        None if gamma is None else positive(gamma, "gamma"),
    )


def step_with(
    config: Configuration, tasks: Sequence[Task], limits: Sequence[Limit], options: StepOptions
) -> StepResult:
    """:func:`step` with its options checked already; the tasks' and limits' models are checked
    here (:func:`qpik._util.compatibility.check_same_model`, cached)."""
    check_same_model(config.model, tasks, limits)
    with config._claimed():
        problem, errors = build_problem(config, tasks, limits, options.dt, options.damping)
    method = METHODS[options.method]
    relaxed_rows: tuple[tuple[str, str], ...] = ()
    try:
        solution = method.solve(problem, options)
    except NoSolutionFound:
        relaxation = relaxed(problem) if method.sees_limits else None
        if relaxation is None:
            raise
        problem, relaxed_rows = relaxation
        solution = method.solve(problem, options)
    return StepResult(
        dq=solution.dq,
        dt=options.dt,
        method=options.method,
        solver=options.solver if method.sees_limits else None,
        status=solution.status,
        task_errors=errors,
        limits_ignored=not method.sees_limits,
        model=config.model,
        computed=StepRecord(problem, solution),
        relaxed=relaxed_rows,
    )


def check_configuration(config: object) -> None:
    """Raise :class:`InvalidParameter` unless ``config`` is a :class:`Configuration`."""
    if not isinstance(config, Configuration):
        raise InvalidParameter(f"config must be a qpik.Configuration, got {config!r}")


def check_items(items: Sequence[object], kind: type, name: str) -> None:
    """Raise :class:`InvalidParameter` unless ``items`` is a list or tuple of ``kind``."""
    if not isinstance(items, list | tuple) and (
        isinstance(items, str | bytes) or not isinstance(items, Sequence)
    ):
        raise InvalidParameter(f"{name} must be a list of {kind.__name__}s, got {items!r}")
    for item in items:
        if not isinstance(item, kind):
            raise InvalidParameter(f"{name} must hold {kind.__name__}s, got {item!r}")


def binding(
    model: mujoco.MjModel,
    problem: Problem,
    solution: Solution,
    relaxed: Collection[tuple[str, str]] = (),
) -> tuple[ActiveLimit, ...]:
    r"""The bounds and rows with non-zero multipliers at the QP's solution; a row whose (limit
    name, label) is in ``relaxed`` (:attr:`StepResult.relaxed`) is marked relaxed.

    The rows' multipliers are the backend's; the bounds' are the solution's own
    (:attr:`Solution.bound_multipliers`, from the last level of a hierarchy) or else follow
    from stationarity, :math:`\mu = -(H \Delta q + c + M_{eq}^\top y + M_{in}^\top z)`
    (:meth:`Problem.bound_multipliers`), which also covers degrees of freedom fixed before the
    solve. A bound binds where the step is at it and :math:`\mu` pushes against it (> 0 at an
    upper bound, < 0 at a lower one); every limit whose own bound is the tightest one there is
    named.
    """
    tolerance = BOUND_TOLERANCE * max(1.0, float(np.abs(problem.linear).max(initial=0.0)))
    active: list[ActiveLimit] = []
    for block, values, sources, side in (
        (problem.equality, solution.equality_multipliers, problem.equality_sources, "equality"),
        (
            problem.inequality,
            solution.inequality_multipliers,
            problem.inequality_sources,
            "inequality",
        ),
    ):
        if block is None or values is None:
            continue
        for k in np.flatnonzero(np.abs(values) > tolerance):
            name, label = sources[k]
            row, multiplier = float(block.vector[k]), float(values[k])
            eased = side == "inequality" and sources[k] in relaxed
            active.append(ActiveLimit(label, side, name, row, multiplier, eased))  # type: ignore[arg-type]
    multipliers = solution.bound_multipliers
    if multipliers is None:
        multipliers = problem.bound_multipliers(
            solution.dq, solution.equality_multipliers, solution.inequality_multipliers
        )
    return (*active, *_binding_bounds(model, problem, solution.dq, multipliers, tolerance))


def _binding_bounds(
    model: mujoco.MjModel,
    problem: Problem,
    dq: np.ndarray,
    multipliers: np.ndarray,
    tolerance: float,
) -> list[ActiveLimit]:
    every_dof = np.arange(model.nv)
    active = []
    for name, box in zip(problem.limit_names, problem.bounds, strict=True):
        if box is None:
            continue
        dofs = every_dof[box.dofs]
        for side, own, final, pushing in (
            ("lower", box.lower, problem.lower[dofs], multipliers[dofs] < -tolerance),
            ("upper", box.upper, problem.upper[dofs], multipliers[dofs] > tolerance),
        ):
            at_bound = np.abs(dq[dofs] - final) <= BOUND_TOLERANCE * np.maximum(1.0, np.abs(final))
            for k in np.flatnonzero((own == final) & at_bound & pushing):
                joint = _dof_name(model, int(dofs[k]))
                bound, multiplier = float(final[k]), float(multipliers[dofs[k]])
                active.append(ActiveLimit(joint, side, name, bound, multiplier))  # type: ignore[arg-type]
    return active


def _dof_name(model: mujoco.MjModel, dof: int) -> str:
    """A joint's name for its one degree of freedom, ``name[i]`` for a ball or free joint's."""
    joint = int(model.dof_jntid[dof])
    name = model.joint(joint).name
    if int(model.jnt_type[joint]) in (mujoco.mjtJoint.mjJNT_BALL, mujoco.mjtJoint.mjJNT_FREE):
        return f"{name}[{dof - int(model.jnt_dofadr[joint])}]"
    return str(name)
