"""daqp (the default), called directly: bounds as its simple bounds, rows with their senses."""

from __future__ import annotations

from typing import Any

import daqp
import numpy as np

from ...exceptions import NoSolutionFound
from ..conditioning import QuadraticProgram
from ..problem import Problem
from ..types import Solution
from .base import Backend, Retry


def qp_daqp(problem: Problem | QuadraticProgram, **settings: Any) -> Solution:
    """Solve the QP with one direct call to daqp, bounds passed as daqp's simple bounds;
    ``settings`` override :data:`BACKEND`'s options."""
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
        **{**BACKEND.options, **settings},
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
