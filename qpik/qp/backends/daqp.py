"""daqp (the default), called directly: bounds as its simple bounds, rows with their senses."""

from __future__ import annotations

from typing import Any

import daqp
import mujoco
import numpy as np

from ...exceptions import NoSolutionFound
from ..conditioning import QuadraticProgram
from ..problem import Problem
from ..types import Solution
from .base import Backend, Retry


def qp_daqp(problem: Problem | QuadraticProgram, **settings: Any) -> Solution:
    """Solve the QP with one direct call to daqp, bounds passed as daqp's simple bounds;
    ``settings`` override :data:`BACKEND`'s options. Where daqp would answer with the
    unconstrained optimum, that is computed without it (:func:`unconstrained_optimum`)."""
    nv = problem.lower.size
    options = {**BACKEND.options, **settings}
    if problem.equality is None and options.get("eps_prox", -1.0) <= 0.0:
        x = unconstrained_optimum(problem)
        if x is not None:
            held = problem.inequality
            return Solution(
                x, "optimal", None, None if held is None else np.zeros(len(held.vector))
            )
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
        **options,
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


def unconstrained_optimum(problem: Problem | QuadraticProgram) -> np.ndarray | None:
    r"""daqp's first iterate, the unconstrained optimum :math:`x = -H^{-1} c`, by MuJoCo's
    Cholesky factorisation :math:`H = L L^\top`, where it is daqp's answer too (the compiled core
    takes the same decision, ``src/plan.cpp``); None where daqp must solve the QP.

    It is taken only where daqp would take it, with a factor 2 to spare, and the QP has no
    equality rows (the caller's check): :math:`H` not diagonal to daqp's ``zero_tol`` (daqp's
    own path for those drops smaller entries), each pivot :math:`p_j = L_{jj}^2` at least
    :data:`UNCONSTRAINED_PIVOT` and above it times the largest, and
    :math:`n \max_j p_j \le` :data:`UNCONSTRAINED_SPREAD` :math:`\min_j p_j` (daqp factors
    :math:`H` as it is, without proximal regularization); :math:`x` strictly inside every bound
    and inequality row, where daqp accepts it within its primal tolerance."""
    hessian = problem.hessian
    n = hessian.shape[0]
    if not (np.abs(np.tril(hessian, -1)) > UNCONSTRAINED_PIVOT / 2).any():
        return None
    factor = np.array(hessian, dtype=float, order="C")
    if mujoco.mju_cholFactor(factor, UNCONSTRAINED_PIVOT) < n:
        return None
    pivots = factor.diagonal() ** 2
    smallest, largest = pivots.min(), pivots.max()
    if not (
        smallest > UNCONSTRAINED_PIVOT * largest and n * largest <= UNCONSTRAINED_SPREAD * smallest
    ):
        return None
    x = np.zeros(n)
    mujoco.mju_cholSolve(x, factor, np.asarray(problem.linear, dtype=float))
    np.negative(x, out=x)
    if not ((problem.lower < x).all() and (x < problem.upper).all()):
        return None
    rows = problem.inequality
    if rows is not None and not (rows.matrix @ x < rows.vector).all():
        return None
    return x


UNCONSTRAINED_PIVOT = 2e-11
"""Twice daqp's default ``zero_tol`` (1e-11): the least pivot, absolute and relative to the
largest, at which :func:`unconstrained_optimum` factors :math:`H` (daqp regularizes at
``zero_tol``)."""
UNCONSTRAINED_SPREAD = 0.1 / (2 * 100 * float(np.finfo(float).eps))
r"""The largest :math:`n \max_j p_j / \min_j p_j` at which :func:`unconstrained_optimum`
factors :math:`H`: half daqp's bound, :math:`n \varepsilon\, 100 \max_j p_j / \min_j p_j \le 0.1`
(its DAQP_COND_DEFER_MARGIN and DAQP_HESSIAN_COND_EPS), below which it factors :math:`H` as it
is."""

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

BACKEND = Backend(
    qp_daqp,
    options={"primal_tol": 1e-12},
    level_options={"eta_prox": 1e-14},
    retry=Retry({"eps_prox": 1e-6}, 0.0),
    exact=True,
)
"""daqp's primal tolerance is tightened from 1e-6 so that clipping its answer into the bounds
cannot break an equality row by more than roundoff.

At the levels of a hierarchy it keeps that ``primal_tol`` of 1e-12. With 1e-10 it stopped with
rows broken by up to 1e-11 and its level's objective above the optimum on which quadprog,
clarabel and daqp held to 1e-12 agree (by 4e-8 of it, on a level of
``tasks/humanoid_feet_first.toml`` at damping 0), and over that scenario's run its steps moved
by up to 4.7e-9 when the basis was rotated (1.8e-9 at 1e-12); the floating base's levels that it
once called infeasible at 1e-12 it now solves (``benchmarks/strict_backends.py``). Its
``eta_prox`` there is 1e-14, not daqp's 1e-6: the stationarity at which its proximal-point
iterations stop, which it runs where a level's Hessian is singular, as at damping 0 that of
every level with fewer rows than the freedom left to it. With 1e-6 they stopped short: on the
humanoid's run at damping 0 the hand's level reached an objective up to 3.1e-7 of it above
quadprog's and clarabel's on the same level problem, the feet's a residual of 1.8e-7 where
theirs is below 3e-14, and the compiled and the Python step, both daqp's, parted by up to 0.031.
A level below the top is solved in the freedom the higher levels leave, where a bound at which
they saturate becomes a row with :data:`qpik.qp.hierarchy.MARGIN` of slack, and nearly opposite
such rows pin directions of that freedom to slivers a few 1e-9 wide.

Its retry runs proximal-point iterations, which converge to the same minimizer where a nearly
singular Hessian makes its active-set steps cycle or call a feasible problem infeasible."""
