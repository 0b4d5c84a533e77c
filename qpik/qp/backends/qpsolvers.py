"""Backends called through qpsolvers: quadprog, osqp, clarabel, and any other it has installed."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse

from ...exceptions import NoSolutionFound
from ...limits.limit import Equality, Inequality
from ..conditioning import QuadraticProgram
from ..problem import Problem
from ..types import Solution
from .base import Backend


def qp_qpsolvers(
    problem: Problem | QuadraticProgram, solver: str, sparse: bool = False, **settings: Any
) -> Solution:
    """Solve the QP with a backend through qpsolvers, with ``settings``; ``sparse`` passes the
    matrices as CSC (osqp's and clarabel's own format).

    The limits' equality and inequality rows go to the backend as its ``A, b`` and ``G, h``.
    A finite answer the backend does not call solved (clarabel's "AlmostSolved", an iteration
    cap) comes back with the backend's status in place of "optimal", for
    :func:`qpik.qp.driver.qp` to verify.
    """
    matrix = scipy.sparse.csc_matrix if sparse else np.asarray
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
            solution = qpsolvers.solve_problem(qp_problem, solver=solver, **settings)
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


def through_qpsolvers(
    solver: str, options: dict[str, Any] | None = None, sparse: bool = False
) -> Any:
    """The ``solve`` of a :class:`Backend` that qpsolvers calls, with ``options`` (its
    :attr:`~Backend.options`) overridden by a call's settings."""
    options = options or {}

    def solve(program: Problem | QuadraticProgram, **settings: Any) -> Solution:
        return qp_qpsolvers(program, solver, sparse, **{**options, **settings})

    return solve


def untuned(solver: str) -> Backend:
    """An installed qpsolvers backend without a module here: its defaults, the default retry."""
    return Backend(through_qpsolvers(solver), options={}, level_options={})


def _multipliers(
    values: np.ndarray | None, rows: Equality | Inequality | None
) -> np.ndarray | None:
    """A backend's multipliers of ``rows`` as an array, zeros where it gave none."""
    if rows is None:
        return None
    if values is None:
        return np.zeros(rows.vector.size)
    return np.array(values, dtype=float).reshape(rows.vector.size)


def _status(solution: qpsolvers.Solution) -> str:
    extras = solution.extras or {}
    for key in ("status", "info"):
        if key in extras:
            return str(getattr(extras[key], "status", extras[key]))
    return "no solution" if not solution.found else "non-finite solution"
