"""The QP of a step, verified: fixed degrees of freedom eliminated, the backend's answer checked
against the original QP, one retry, and :class:`NoSolutionFound` if that fails too."""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np

from ..exceptions import NoSolutionFound
from ..limits.limit import Equality, Inequality
from .backends import backend
from .backends.base import Backend, Retry
from .conditioning import QuadraticProgram, condition
from .problem import Problem
from .types import Solution
from .verification import broken


def qp(problem: Problem, solver: str = "daqp", options: dict[str, Any] | None = None) -> Solution:
    """Solve the QP: with the backend ``solver`` (:func:`qpik.qp.backends.backend`: daqp and proxqp
    called directly, the others through qpsolvers). All give
    the same step and multipliers.

    Degrees of freedom whose bounds meet (a zero speed limit, a joint at its range's end
    asked to move out) are fixed and eliminated first, which some backends need. The backend
    sees the QP as it is where it is well scaled, else conditioned
    (:func:`qpik.qp.conditioning.condition`: same minimizer, numbers near 1), and its answer is
    verified against the original bounds, rows and optimality
    conditions (:func:`qpik.qp.verification.broken`). An answer that fails, or a refusal, is
    retried once (the backend's
    :attr:`~qpik.qp.backends.Backend.retry`); if that fails too,
    :class:`NoSolutionFound` says what each try gave. An accepted step is never silently
    wrong.

    The solution is clipped into the bounds. The clip only removes a backend's round-off or
    tolerance-level overshoot (below 1e-9 with the backends' options, checked), so that limits
    hold exactly after integration.

    ``options`` override the backend's :attr:`~qpik.qp.backends.Backend.options` (a retry's
    override both).

    Raises:
        InvalidParameter: if ``solver`` is not installed.
        NoSolutionFound: if the backend, retried, reports no solution or one that breaks the
            QP's bounds, rows or optimality conditions.
    """
    fixed = problem.lower == problem.upper
    if fixed.any() or not fixed.size:
        return _qp_with_fixed_dofs(problem, solver, fixed, options or {})
    return _verified(problem, _program(problem), solver, options or {})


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
    conditioned, as the backend's retry says."""
    failures = []
    lowest, highest = WELL_SCALED
    diagonal = program.hessian.diagonal()
    scaled = bool(lowest <= diagonal.min() and diagonal.max() <= highest)
    facts = backend(solver)
    for retry in (None, facts.retry):
        attempt = "as given" if scaled else "conditioned"
        if retry is not None:
            scaled = not retry.conditioned
            how = "as given" if scaled else "conditioned"
            attempt = f"retried {how} ({_describe(retry)})"
        try:
            solution = _conditioned(program, facts, options, retry, condition_it=not scaled)
        except NoSolutionFound as error:
            failures.append(f"{attempt}: {error.status}")
            continue
        fault = broken(
            program,
            solution.dq,
            solution.equality_multipliers,
            solution.inequality_multipliers,
            optimality=not facts.exact,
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


def _describe(retry: Retry) -> str:
    parts = [f"{key}={value:g}" for key, value in retry.settings.items()]
    if retry.regularization:
        parts.append(f"Hessian regularized by {retry.regularization:g}")
    return ", ".join(parts)


def _conditioned(
    program: QuadraticProgram,
    facts: Backend,
    options: dict[str, Any],
    retry: Retry | None,
    condition_it: bool,
) -> Solution:
    """One backend call on ``program``, conditioned or not; the answer in ``program``'s terms."""
    settings = options if retry is None else {**options, **retry.settings}
    if not condition_it:
        return facts.solve(program, **settings)
    scaled, scaling = condition(program)
    if retry is not None:
        if retry.regularization:
            hessian = scaled.hessian.copy()
            hessian.ravel()[:: hessian.shape[0] + 1] += retry.regularization
            scaled = scaled._replace(hessian=hessian)
    solution = facts.solve(scaled, **settings)
    return Solution(
        solution.dq * scaling.columns,
        solution.status,
        _rescaled(solution.equality_multipliers, scaling.equality_rows, scaling.objective),
        _rescaled(solution.inequality_multipliers, scaling.inequality_rows, scaling.objective),
    )


def _rescaled(
    values: np.ndarray | None, scale: np.ndarray | None, objective: float
) -> np.ndarray | None:
    return None if values is None or scale is None else values * (scale * objective)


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
