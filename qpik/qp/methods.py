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

from ..exceptions import InvalidParameter, NoSolutionFound
from ..limits.limit import Equality, Inequality
from .conditioning import QuadraticProgram, condition
from .damping import AdaptiveDamping
from .hierarchy import strict_qp
from .nullspace import nullspace
from .problem import Problem
from .verification import broken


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
            itself (a hierarchy's last level, see :func:`qpik.qp.hierarchy.strict_qp`); None where
            they follow from the problem's stationarity (:meth:`Problem.bound_multipliers`).
    """

    dq: np.ndarray
    status: str
    equality_multipliers: np.ndarray | None = None
    inequality_multipliers: np.ndarray | None = None
    bound_multipliers: np.ndarray | None = None


class StepRecord(NamedTuple):
    """A step's problem and its method's solution, held by value: what the Python path keeps,
    and what a compiled step becomes when it is pickled or copied (it then leaves its plan)."""

    problem: Problem
    solution: Solution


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
    "clarabel": {
        "tol_gap_abs": 1e-16,
        "tol_gap_rel": 1e-16,
        "tol_feas": 1e-14,
        "tol_ktratio": 1e-12,
    },
    "proxqp": {"eps_abs": 1e-12, "eps_rel": 0.0, "mu_in": 1e-3, "max_iter": 100},
}
"""Tolerances under which every backend gives the same step (to 1e-6 or better); any other
installed qpsolvers backend runs with its defaults.

daqp's primal tolerance is tightened from 1e-6 so that clipping its answer into the bounds cannot
break an equality row by more than roundoff; proxqp's ``mu_in`` is lowered from 0.1 because with
it proxqp called feasible no-slip steps (a base's step at a corner of its speed box) primal
infeasible. clarabel's gap and KKT tolerances are tightened below 1e-12: with 1e-12 its steps
were up to 5e-6 off daqp's at small costs and damping. proxqp's iterations are capped at 100:
on numerically hopeless problems (pose cost 1e20) it spent 85 s on one step, now under a
second; a well-posed step takes it a few tens. Every answer is verified anyway
(:func:`qpik.qp.verification.broken`).
"""

LEVEL_OPTIONS: dict[str, dict[str, Any]] = {
    "daqp": {"eta_prox": 1e-14},
    "proxqp": {
        "eps_abs": 1e-12,
        "eps_rel": 0.0,
        "mu_in": 1e-8,
        "eps_primal_inf": 1e-14,
        "initial_guess": "NO_INITIAL_GUESS",
    },
}
"""The backends' options for the levels of a hierarchy (:func:`qpik.qp.hierarchy.strict_qp`) where they
differ from :data:`SOLVER_OPTIONS` (they override its entries); ``python
benchmarks/strict_backends.py`` measures them (``--set`` changes one). A level below the top is
solved in the freedom the higher levels leave, where a bound at which they saturate becomes a row
with :data:`qpik.qp.hierarchy.MARGIN` of slack, and nearly opposite such rows pin directions of that
freedom to slivers a few 1e-9 wide.

daqp keeps :data:`SOLVER_OPTIONS`' ``primal_tol`` of 1e-12 there, as at one level. With 1e-10 it
stopped with rows broken by up to 1e-11 and its level's objective above the optimum on which
quadprog, clarabel and daqp held to 1e-12 agree (by 4e-8 of it, on a level of
``tasks/humanoid_feet_first.toml`` at damping 0), and over that scenario's run its steps moved
by up to 4.7e-9 when the basis was rotated (1.8e-9 at 1e-12); the floating base's levels that it
once called infeasible at 1e-12 it now solves (``benchmarks/strict_backends.py``). Its
``eta_prox`` is 1e-14, not daqp's 1e-6: the stationarity at which its proximal-point
iterations stop, which it runs where a level's Hessian is singular, as at damping 0 that of
every level with fewer rows than the freedom left to it. With 1e-6 they stopped short: on the
humanoid's run at damping 0 the hand's level reached an objective up to 3.1e-7 of it above
quadprog's and clarabel's on the same level problem, the feet's a residual of 1.8e-7 where
theirs is below 3e-14, and the compiled and the Python step, both daqp's, parted by up to 0.031.

proxqp (called directly, :func:`qp_proxqp`) needs three changes, each of which, undone, makes it
refuse steps of ``tasks/quad_panda_feet_first.toml`` or ``tasks/panda_hand_over_elbow.toml``:

* ``eps_primal_inf`` 1e-14 (from 1e-4): proxsuite 0.8's primal infeasibility test counts the
  missing lower side of a row (-inf, kept as -1e20) with the wrong sign, so that a step which
  lowers a multiplier passes for a certificate; with 1e-4 proxqp called levels infeasible
  where ``z = 0`` is feasible. No level is infeasible, and an infeasible answer fails
  verification anyway.
* ``initial_guess`` none (from the minimizer with the equality rows alone, here the unconstrained
  one, far outside the slivers): it starts from ``z = 0``. From that guess it also stopped
  0.022 rad from daqp's step, and verification, whose tests are first-order, accepted it.
* ``mu_in`` 1e-8, its floor: with 1e-3 or 1e-5 it still called levels infeasible.

With them its steps are within 3.2e-7 of daqp's there. clarabel runs with
:data:`SOLVER_OPTIONS`' tolerances: with 1e-11 it left multipliers on rows that do not bind (4 of
the floating base's 300 steps refused, others 4.6e-5 from daqp's). osqp is not a backend for
strict priorities: at its tolerances it reaches its iteration limit on levels pinned to slivers,
and no other setting tried (looser tolerances, a fixed ``rho``) solves them."""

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
    """Solve the QP: daqp directly for "daqp" (:func:`qp_daqp`), proxqp directly for "proxqp"
    (:func:`qp_proxqp`), any other backend through qpsolvers (:func:`qp_qpsolvers`). All give
    the same step and multipliers.

    Degrees of freedom whose bounds meet (a zero speed limit, a joint at its range's end
    asked to move out) are fixed and eliminated first, which some backends need. The backend
    sees the QP as it is where it is well scaled, else conditioned
    (:func:`qpik.qp.conditioning.condition`: same minimizer, numbers near 1), and its answer is
    verified against the original bounds, rows and optimality
    conditions (:func:`qpik.qp.verification.broken`). An answer that fails, or a refusal, is
    retried once (:class:`Retry`, :data:`RETRIES`); if that fails too,
    :class:`NoSolutionFound` says what each try gave. An accepted step is never silently
    wrong.

    The solution is clipped into the bounds. The clip only removes a backend's round-off or
    tolerance-level overshoot (below 1e-9 with :data:`SOLVER_OPTIONS`, checked), so that limits
    hold exactly after integration.

    ``options`` override the backend's :data:`SOLVER_OPTIONS` (a retry's override both).

    Raises:
        InvalidParameter: if ``solver`` is not installed.
        NoSolutionFound: if the backend, retried, reports no solution or one that breaks the
            QP's bounds, rows or optimality conditions.
    """
    fixed = problem.lower == problem.upper
    if fixed.any() or not fixed.size:
        return _qp_with_fixed_dofs(problem, solver, fixed, options or {})
    return _verified(problem, _program(problem), solver, options or {})


class Retry(NamedTuple):
    r"""How a backend retries once, after a refusal or an answer that fails verification.

    Attributes:
        settings: Backend settings that replace :data:`SOLVER_OPTIONS`' for the retry.
        regularization: :math:`\epsilon` added to the conditioned Hessian's diagonal (only
            when ``conditioned``), whose largest entry is 1, :math:`DHD / \sigma + \epsilon I`:
            a relative change of the curvature by :math:`\epsilon`,
            within what double precision resolves when large costs and a small damping
            make :math:`H` numerically singular. The answer is still verified against the
            original QP.
        conditioned: Whether the retry sees the conditioned QP or the QP as it is.
    """

    settings: dict[str, Any]
    regularization: float
    conditioned: bool = True


RETRIES: dict[str, Retry] = {
    "daqp": Retry({"eps_prox": 1e-6}, 0.0),
    "clarabel": Retry(
        {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}, 0.0, conditioned=False
    ),
    "proxqp": Retry({"mu_in": 1e-1}, 1e-12),
}
"""The one retry of each backend: daqp runs proximal-point iterations, which converge to the
same minimizer where a nearly singular Hessian makes its active-set steps cycle or call a
feasible problem infeasible; clarabel, which may stop short of its tightest tolerances
("AlmostSolved"), runs to looser ones on the QP as it is (its own equilibration then does
better than on the conditioned one); proxqp goes back to its default ``mu_in`` on a
regularized Hessian. Any other backend retries with :data:`DEFAULT_RETRY`."""

DEFAULT_RETRY = Retry({}, 1e-12)
"""The retry of a backend not in :data:`RETRIES`: a regularized Hessian (quadprog's Cholesky
factorization refuses a numerically singular one)."""


def _program(problem: Problem | QuadraticProgram) -> QuadraticProgram:
    return QuadraticProgram(
        problem.hessian,
        problem.linear,
        problem.lower,
        problem.upper,
        problem.equality,
        problem.inequality,
    )


def _verified(
    problem: Problem, program: QuadraticProgram, solver: str, options: dict[str, Any]
) -> Solution:
    """The backend's verified solution of ``program`` (``problem``'s, maybe reduced): tried as
    it is where it is well scaled (:data:`WELL_SCALED`), else conditioned; then once more,
    conditioned, as :data:`RETRIES` says."""
    failures = []
    lowest, highest = WELL_SCALED
    diagonal = program.hessian.diagonal()
    scaled = bool(lowest <= diagonal.min() and diagonal.max() <= highest)
    for retry in (None, RETRIES.get(solver, DEFAULT_RETRY)):
        attempt = "as given" if scaled else "conditioned"
        if retry is not None:
            scaled = not retry.conditioned
            how = "as given" if scaled else "conditioned"
            attempt = f"retried {how} ({_describe(retry)})"
        try:
            solution = _conditioned(program, solver, options, retry, condition_it=not scaled)
        except NoSolutionFound as error:
            failures.append(f"{attempt}: {error.status}")
            continue
        fault = broken(
            program,
            solution.dq,
            solution.equality_multipliers,
            solution.inequality_multipliers,
            optimality=solver not in EXACT_SOLVERS,
        )
        if fault is None:
            np.maximum(solution.dq, program.lower, out=solution.dq)
            np.minimum(solution.dq, program.upper, out=solution.dq)
            return solution if solution.status == "optimal" else solution._replace(status="optimal")
        told = "" if solution.status == "optimal" else f"{solution.status}, "
        failures.append(f"{attempt}: {told}{fault}")
    raise NoSolutionFound(problem, solver, "; ".join(failures))


WELL_SCALED = (1e-6, 1e6)
"""Range of the Hessian's diagonal within which a QP first goes to the backend as it is;
outside it, or on the retry, conditioned (:func:`qpik.qp.conditioning.condition`). The compiled
core takes the same decision and conditions the same way (``src/plan.cpp``)."""

EXACT_SOLVERS = ("daqp",)
"""Active-set backends, whose answer solves the KKT system of its final working set and whose
multipliers they check for sign: their steps are verified for feasibility only. The other
backends' are verified for optimality too (:data:`qpik.qp.verification.OPTIMALITY_TOLERANCE`)."""


def _describe(retry: Retry) -> str:
    parts = [f"{key}={value:g}" for key, value in retry.settings.items()]
    if retry.regularization:
        parts.append(f"Hessian regularized by {retry.regularization:g}")
    return ", ".join(parts)


def _conditioned(
    program: QuadraticProgram,
    solver: str,
    options: dict[str, Any],
    retry: Retry | None,
    condition_it: bool,
) -> Solution:
    """One backend call on ``program``, conditioned or not; the answer in ``program``'s terms."""
    settings = options if retry is None else {**options, **retry.settings}
    if not condition_it:
        return _call(program, solver, settings)
    scaled, scaling = condition(program)
    if retry is not None:
        if retry.regularization:
            hessian = scaled.hessian.copy()
            hessian.ravel()[:: hessian.shape[0] + 1] += retry.regularization
            scaled = scaled._replace(hessian=hessian)
    solution = _call(scaled, solver, settings)
    return Solution(
        solution.dq * scaling.columns,
        solution.status,
        _rescaled(solution.equality_multipliers, scaling.equality_rows, scaling.objective),
        _rescaled(solution.inequality_multipliers, scaling.inequality_rows, scaling.objective),
    )


def _call(program: QuadraticProgram, solver: str, settings: dict[str, Any]) -> Solution:
    if solver == "daqp":
        return qp_daqp(program, **settings)
    if solver == "proxqp":
        return qp_proxqp(program, **settings)
    return qp_qpsolvers(program, solver, **settings)


def _rescaled(
    values: np.ndarray | None, scale: np.ndarray | None, objective: float
) -> np.ndarray | None:
    return None if values is None or scale is None else values * (scale * objective)


def qp_daqp(problem: Problem | QuadraticProgram, **settings: Any) -> Solution:
    """Solve the QP with one direct call to daqp, bounds passed as daqp's simple bounds;
    ``settings`` override :data:`SOLVER_OPTIONS`'s."""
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
        problem.hessian,
        problem.linear,
        rows,
        upper,
        lower,
        sense,
        **{**SOLVER_OPTIONS["daqp"], **settings},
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
    problem: Problem, solver: str, fixed: np.ndarray, options: dict[str, Any]
) -> Solution:
    """Solve for the free degrees of freedom with the fixed ones moved to the right-hand sides."""
    x = problem.lower.copy()
    free = ~fixed
    if not free.any():
        solution = Solution(
            x,
            "optimal",
            None if problem.equality is None else np.zeros(problem.equality.vector.size),
            None if problem.inequality is None else np.zeros(problem.inequality.vector.size),
        )
        fault = broken(
            _program(problem), x, solution.equality_multipliers, solution.inequality_multipliers
        )
        if fault is not None:
            raise NoSolutionFound(problem, solver, f"every degree of freedom fixed: {fault}")
        return solution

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
    solution = _verified(problem, _program(reduced), solver, options)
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


def qp_qpsolvers(problem: Problem | QuadraticProgram, solver: str, **settings: Any) -> Solution:
    """Solve the QP with a backend through qpsolvers; ``settings`` override
    :data:`SOLVER_OPTIONS`'.

    The limits' equality and inequality rows go to the backend as its ``A, b`` and ``G, h``.
    A finite answer the backend does not call solved (clarabel's "AlmostSolved", an iteration
    cap) comes back with the backend's status in place of "optimal", for :func:`qp` to verify.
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
            options = {**SOLVER_OPTIONS.get(solver, {}), **settings}
            solution = qpsolvers.solve_problem(qp_problem, solver=solver, **options)
        except Exception as error:  # the backend's own errors (QPError, OSQPException, ...)
            raise NoSolutionFound(problem, solver, f"{type(error).__name__}: {error}") from error
    if solution.x is None or not np.all(np.isfinite(solution.x)):
        raise NoSolutionFound(problem, solver, _status(solution))
    return Solution(
        np.array(solution.x, dtype=float),
        "optimal" if solution.found else _status(solution),
        _multipliers(solution.y, equality),
        _multipliers(solution.z, inequality),
    )


def qp_proxqp(problem: Problem | QuadraticProgram, **settings: Any) -> Solution:
    """Solve the QP with proxqp's dense solver, as qpsolvers calls it (its backend, defaults and
    rows: the limits' rows, then the bounds as rows) but through a ``proxqp.dense.QP``, whose
    settings include what ``proxqp.dense.solve`` does not take, such as ``eps_primal_inf``
    (:data:`LEVEL_OPTIONS`). Degrees of freedom without a bound get no row (qpsolvers gives
    them one, from -inf to inf, which constrains nothing).

    ``settings`` override :data:`SOLVER_OPTIONS`': ``mu_in``, ``mu_eq`` and ``rho`` go to
    ``init`` (as ``proxqp.dense.solve`` passes them), ``initial_guess`` names a
    ``proxqp.InitialGuess``, the others are ``proxqp.Settings``. A finite answer proxqp does not
    call solved comes back with its status in place of "optimal", for :func:`qp` to verify, as
    from :func:`qp_qpsolvers`.
    """
    check_solver("proxqp")
    from proxsuite import proxqp

    options = {**SOLVER_OPTIONS["proxqp"], **settings}
    equality, inequality = problem.equality, problem.inequality
    bounded = np.isfinite(problem.lower) | np.isfinite(problem.upper)
    matrices = [np.eye(problem.lower.size)[bounded]]
    lowers, uppers = [problem.lower[bounded]], [problem.upper[bounded]]
    if inequality is not None:
        matrices.insert(0, inequality.matrix)
        lowers.insert(0, np.full(inequality.vector.size, -np.inf))
        uppers.insert(0, inequality.vector)
    rows = np.concatenate(matrices)
    backend = proxqp.dense.QP(
        problem.lower.size,
        0 if equality is None else equality.vector.size,
        len(rows),
        dense_backend=proxqp.dense.DenseBackend.PrimalDualLDLT,
    )
    steps = {key: options.pop(key) for key in ("rho", "mu_eq", "mu_in") if key in options}
    guess = options.pop("initial_guess", "EQUALITY_CONSTRAINED_INITIAL_GUESS")
    backend.settings.initial_guess = getattr(proxqp.InitialGuess, guess)
    for key, value in options.items():
        setattr(backend.settings, key, value)
    try:
        backend.init(
            problem.hessian,
            problem.linear,
            None if equality is None else equality.matrix,
            None if equality is None else equality.vector,
            rows,
            np.concatenate(lowers),
            np.concatenate(uppers),
            manual_minimal_H_eigenvalue=0.0,  # what proxqp.dense.solve passes
            **steps,
        )
        backend.solve()
    except Exception as error:  # proxsuite's own errors
        raise NoSolutionFound(problem, "proxqp", f"{type(error).__name__}: {error}") from error
    results = backend.results
    x = np.array(results.x, dtype=float)
    if not np.all(np.isfinite(x)):
        raise NoSolutionFound(problem, "proxqp", str(results.info.status))
    solved = results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
    return Solution(
        x,
        "optimal" if solved else str(results.info.status),
        None if equality is None else np.array(results.y, dtype=float),
        None if inequality is None else np.array(results.z[: inequality.vector.size], dtype=float),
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
    """The QP; with several priority levels, one QP per level (:func:`qpik.qp.hierarchy.strict_qp`)."""
    if problem.levels:
        settings = LEVEL_OPTIONS.get(options.solver, {})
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
(:mod:`qpik.qp.hierarchy`) and "nullspace" by null-space projection (:mod:`qpik.qp.nullspace`); "dls",
"pinv" and "transpose" weigh every task together, whatever its priority."""
