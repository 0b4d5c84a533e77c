"""Ways to compute a step from a Problem: the QP and the unconstrained textbook methods, by name."""

from __future__ import annotations

import difflib
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple, TypeVar

import daqp
import numpy as np
import qpsolvers
import scipy.sparse

from .damping import AdaptiveDamping
from .exceptions import InvalidParameter, NoSolutionFound
from .hierarchy import strict_qp
from .limits.limit import Equality, Inequality
from .nullspace import nullspace
from .problem import Problem


@dataclass(frozen=True, slots=True)
class StepOptions:
    r"""How a step is computed, checked once by :func:`qpik.step` or :func:`qpik.solve`.

    Attributes:
        dt: Timestep [s].
        damping: :math:`\lambda \ge 0`, or an :class:`AdaptiveDamping` law.
        method: A name in :data:`METHODS`.
        solver: QP backend of "qp", by its qpsolvers name.
        gamma: Step length of "transpose", or None for the best one.
    """

    dt: float
    damping: float | AdaptiveDamping
    method: str
    solver: str
    gamma: float | None


class Solution(NamedTuple):
    """What a method returns.

    Attributes:
        dq: The step ``(nv,)``.
        status: "optimal" for the QP, "closed form" for the unconstrained methods.
        equality_multipliers: The QP's Lagrange multipliers of ``problem.equality`` (its rows'
            order), None for the unconstrained methods or without equality rows.
        inequality_multipliers: Likewise for ``problem.inequality``; each >= 0.
        bound_multipliers: The bounds' multipliers ``(nv,)`` where the method worked them out
            itself (a hierarchy's last level, see :func:`qpik.hierarchy.strict_qp`); None where
            they follow from the problem's stationarity (:meth:`Problem.bound_multipliers`).
    """

    dq: np.ndarray
    status: str
    equality_multipliers: np.ndarray | None = None
    inequality_multipliers: np.ndarray | None = None
    bound_multipliers: np.ndarray | None = None


class Method(NamedTuple):
    """A way to compute a step.

    Attributes:
        solve: ``solve(problem, options) -> Solution``.
        sees_limits: Whether the method respects the problem's bounds and rows; the others
            ignore them, and their results say so.
    """

    solve: Callable[[Problem, StepOptions], Solution]
    sees_limits: bool


SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "daqp": {"primal_tol": 1e-12},
    "quadprog": {},
    "osqp": {"eps_abs": 1e-12, "eps_rel": 1e-12, "polish": True, "max_iter": 100_000},
    "clarabel": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12},
    "proxqp": {"eps_abs": 1e-12, "eps_rel": 0.0, "mu_in": 1e-3},
}
"""Tolerances under which every backend gives the same step (to 1e-6 or better); any other
installed qpsolvers backend runs with its defaults.

daqp's primal tolerance is tightened from 1e-6 so that clipping its answer into the bounds cannot
break an equality row by more than roundoff; proxqp's ``mu_in`` is lowered from 0.1 because with
it proxqp called feasible no-slip steps (a base's step at a corner of its speed box) primal
infeasible.
"""

LEVEL_OPTIONS: dict[str, dict[str, Any]] = {
    "daqp": {"primal_tol": 1e-10},
    "proxqp": {"eps_abs": 1e-12, "eps_rel": 0.0},
    "clarabel": {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11},
}
"""The backends' options for the levels of a hierarchy (:func:`qpik.hierarchy.strict_qp`) where
they differ from :data:`SOLVER_OPTIONS`. A level below the top is solved in the freedom the
higher levels leave, where bounds at which the higher levels saturate meet the level's rows at
zero slack; there daqp reached a violation of about 3e-12 and, held to 1e-12, called such
(feasible) levels infeasible. The step's overshoot stays below 1e-10 and is clipped. clarabel,
held to 1e-12, ended such levels "almost solved"; at 1e-11 it solves them, within 3e-6 of daqp's
step.
proxqp runs with its default ``mu_in``, with which it solves more levels than with
:data:`SOLVER_OPTIONS`', but not a level whose free directions the bounds pin to a sliver (it
calls them primal infeasible): proxqp is not yet a backend for strict priorities."""

SPARSE_SOLVERS = ("osqp", "clarabel")


def check_solver(solver: str) -> None:
    """Raise :class:`InvalidParameter` unless ``solver`` is a QP backend installed here."""
    if solver not in qpsolvers.available_solvers:
        installed = sorted(qpsolvers.available_solvers)
        close = difflib.get_close_matches(str(solver), installed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise InvalidParameter(
            f"QP solver {solver!r} is not installed{hint}; installed: {installed}"
        )


def qp(problem: Problem, solver: str = "daqp", options: dict[str, Any] | None = None) -> Solution:
    """Solve the QP: daqp directly for "daqp" (:func:`qp_daqp`), any other backend through
    qpsolvers (:func:`qp_qpsolvers`). Both give the same step and multipliers.

    Degrees of freedom whose bounds meet (a zero speed limit, a joint at its range's end
    asked to move out) are fixed and eliminated first, which some backends need.

    The solution is clipped into the bounds. The clip only removes a backend's round-off or
    tolerance-level overshoot (below 1e-9 with :data:`SOLVER_OPTIONS`), so that limits hold
    exactly after integration.

    ``options`` replace the backend's :data:`SOLVER_OPTIONS`.

    Raises:
        InvalidParameter: if ``solver`` is not installed.
        NoSolutionFound: if the backend reports no solution or a non-finite one.
    """
    fixed = problem.lower == problem.upper
    if fixed.any():
        return _qp_with_fixed_dofs(problem, solver, fixed, options)
    if options is None:
        options = SOLVER_OPTIONS.get(solver, {})
    if solver == "daqp":
        solution = qp_daqp(problem, options)
    else:
        solution = qp_qpsolvers(problem, solver, options)
    np.maximum(solution.dq, problem.lower, out=solution.dq)
    np.minimum(solution.dq, problem.upper, out=solution.dq)
    return solution


def qp_daqp(problem: Problem, options: dict[str, Any] = SOLVER_OPTIONS["daqp"]) -> Solution:
    """Solve the QP with one direct call to daqp, bounds passed as daqp's simple bounds."""
    nv = problem.lower.size
    upper, lower, sense = problem.upper, problem.lower, _SENSES.get(nv)
    if sense is None:
        sense = _SENSES[nv] = np.zeros(nv, dtype=np.intc)
    rows = _EMPTY.get(nv)
    if rows is None:
        rows = _EMPTY[nv] = np.zeros((0, nv))
    equality, inequality = problem.equality, problem.inequality
    if equality is not None or inequality is not None:
        matrices, uppers, lowers, senses = [], [upper], [lower], [sense]
        for block, kind in ((equality, _DAQP_EQUAL), (inequality, 0)):
            if block is not None:
                size = block.vector.size
                matrices.append(block.matrix)
                uppers.append(block.vector)
                lowers.append(block.vector if kind == _DAQP_EQUAL else np.full(size, -np.inf))
                senses.append(np.full(size, kind, dtype=np.intc))
        rows, upper = np.concatenate(matrices), np.concatenate(uppers)
        lower, sense = np.concatenate(lowers), np.concatenate(senses)
    x, _, exitflag, info = daqp.solve(
        problem.hessian, problem.linear, rows, upper, lower, sense, **options
    )
    if exitflag < 1 or not np.isfinite(x).all():
        raise NoSolutionFound(problem, "daqp", _DAQP_STATUS.get(exitflag, f"exit flag {exitflag}"))
    multipliers = info["lam"][nv:]
    split = 0 if equality is None else equality.vector.size
    return Solution(
        x,
        "optimal",
        None if equality is None else multipliers[:split],
        None if inequality is None else multipliers[split:],
    )


_Rows = TypeVar("_Rows", Equality, Inequality)


def _qp_with_fixed_dofs(
    problem: Problem, solver: str, fixed: np.ndarray, options: dict[str, Any] | None
) -> Solution:
    """Solve for the free degrees of freedom with the fixed ones moved to the right-hand sides."""
    x = problem.lower.copy()
    free = ~fixed
    if not free.any():
        return Solution(
            x,
            "optimal",
            None if problem.equality is None else np.zeros(problem.equality.vector.size),
            None if problem.inequality is None else np.zeros(problem.inequality.vector.size),
        )

    def shifted(rows: _Rows | None) -> _Rows | None:
        if rows is None:
            return None
        return type(rows)(rows.matrix[:, free], rows.vector - rows.matrix[:, fixed] @ x[fixed])

    reduced = Problem(
        problem.jacobian[:, free],
        problem.target - problem.jacobian[:, fixed] @ x[fixed],
        problem.damping,
        problem.lower[free],
        problem.upper[free],
        equality=shifted(problem.equality),
        inequality=shifted(problem.inequality),
    )
    try:
        solution = qp(reduced, solver, options)
    except NoSolutionFound as error:
        raise NoSolutionFound(problem, error.solver, error.status) from error
    x[free] = solution.dq
    return solution._replace(dq=x)


_DAQP_EQUAL = 5
"""daqp's ``sense`` flag for an equality row (0 is an inequality)."""
_SENSES: dict[int, np.ndarray] = {}
_EMPTY: dict[int, np.ndarray] = {}
_DAQP_STATUS = {
    -1: "infeasible",
    -2: "cycling detected",
    -3: "unbounded",
    -4: "iteration limit reached",
    -5: "non-convex problem",
    -6: "initial working set overdetermined",
}


def qp_qpsolvers(problem: Problem, solver: str, options: dict[str, Any] | None = None) -> Solution:
    """Solve the QP with a backend through qpsolvers.

    The limits' equality and inequality rows go to the backend as its ``A, b`` and ``G, h``.
    """
    check_solver(solver)
    matrix = scipy.sparse.csc_matrix if solver in SPARSE_SOLVERS else np.asarray
    equality, inequality = problem.equality, problem.inequality
    qp_problem = qpsolvers.Problem(
        matrix(problem.hessian),
        problem.linear,
        G=None if inequality is None else matrix(inequality.matrix),
        h=None if inequality is None else inequality.vector,
        A=None if equality is None else matrix(equality.matrix),
        b=None if equality is None else equality.vector,
        lb=problem.lower,
        ub=problem.upper,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            if options is None:
                options = SOLVER_OPTIONS.get(solver, {})
            solution = qpsolvers.solve_problem(qp_problem, solver=solver, **options)
        except qpsolvers.QPError as error:
            raise NoSolutionFound(problem, solver, f"{type(error).__name__}: {error}") from error
    if not solution.found or solution.x is None or not np.all(np.isfinite(solution.x)):
        raise NoSolutionFound(problem, solver, _status(solution))
    return Solution(
        np.array(solution.x, dtype=float),
        "optimal",
        _multipliers(solution.y, equality),
        _multipliers(solution.z, inequality),
    )


def _multipliers(
    values: np.ndarray | None, rows: Equality | Inequality | None
) -> np.ndarray | None:
    """A backend's multipliers of ``rows`` as an array, zeros where it gave none."""
    if rows is None:
        return None
    if values is None:
        return np.zeros(rows.vector.size)
    return np.array(values, dtype=float).reshape(rows.vector.size)


def dls(problem: Problem) -> np.ndarray:
    r"""Closed-form DLS :math:`A^\top (A A^\top + \lambda^2 I)^{-1} b`, limits ignored.

    Solved in the smaller of the task space and the joint space (the same step when
    :math:`\lambda > 0`).
    """
    jacobian, target, damping = problem.jacobian, problem.target, problem.damping
    m, nv = jacobian.shape
    if m <= nv:
        gram = jacobian @ jacobian.T + damping**2 * np.eye(m)
        return jacobian.T @ _solve_symmetric(problem, gram, target)
    return _solve_symmetric(problem, problem.hessian, -problem.linear)


def pinv(problem: Problem) -> np.ndarray:
    r"""Pseudoinverse step :math:`A^+ b` (minimum-norm least squares by SVD), limits ignored."""
    return np.linalg.lstsq(problem.jacobian, problem.target, rcond=None)[0]


def transpose(problem: Problem, gamma: float | None = None) -> np.ndarray:
    r"""Jacobian-transpose step :math:`\gamma A^\top b`, limits ignored.

    With ``gamma=None`` it takes the step length that best reduces the linearised error,
    :math:`\gamma = \langle b, A A^\top b\rangle / \|A A^\top b\|^2` (Buss, 2004).
    """
    direction = problem.jacobian.T @ problem.target
    if gamma is None:
        image = problem.jacobian @ direction
        norm = float(image @ image)
        gamma = float(problem.target @ image) / norm if norm > 0.0 else 0.0
    return gamma * direction


def _solve_symmetric(problem: Problem, matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(matrix, vector)
    except np.linalg.LinAlgError as error:
        status = (
            f"singular system: damping {problem.damping:g} does not regularize it; "
            "use a larger damping (or method='pinv')"
        )
        raise NoSolutionFound(problem, "dls", status) from error


def _status(solution: qpsolvers.Solution) -> str:
    extras = solution.extras or {}
    for key in ("status", "info"):
        if key in extras:
            return str(getattr(extras[key], "status", extras[key]))
    return "no solution" if not solution.found else "non-finite solution"


def _qp_method(problem: Problem, options: StepOptions) -> Solution:
    """The QP; with several priority levels, one QP per level (:func:`qpik.hierarchy.strict_qp`)."""
    if problem.levels:
        settings = LEVEL_OPTIONS.get(options.solver, SOLVER_OPTIONS.get(options.solver, {}))
        return strict_qp(problem, lambda level: qp(level, options.solver, settings))
    return qp(problem, options.solver)


def _closed_form(step: Callable[[Problem, StepOptions], np.ndarray]) -> Method:
    """A method that ignores the limits: its step, checked finite."""

    def solve(problem: Problem, options: StepOptions) -> Solution:
        dq = step(problem, options)
        if not np.all(np.isfinite(dq)):
            raise NoSolutionFound(problem, options.method, "non-finite step")
        return Solution(dq, "closed form")

    return Method(solve, sees_limits=False)


METHODS: dict[str, Method] = {
    "qp": Method(_qp_method, sees_limits=True),
    "dls": _closed_form(lambda problem, options: dls(problem)),
    "pinv": _closed_form(lambda problem, options: pinv(problem)),
    "transpose": _closed_form(lambda problem, options: transpose(problem, options.gamma)),
    "nullspace": _closed_form(lambda problem, options: nullspace(problem)),
}
"""The methods :func:`qpik.step` accepts, by name. "qp" solves priority levels lexicographically
(:mod:`qpik.hierarchy`) and "nullspace" by null-space projection (:mod:`qpik.nullspace`); "dls",
"pinv" and "transpose" weigh every task together, whatever its priority."""
