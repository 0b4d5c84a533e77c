"""Verification: whether a backend's answer to a QP is feasible and optimal, checked on the data."""

from __future__ import annotations

import numpy as np

from .conditioning import QuadraticProgram

FEASIBILITY_TOLERANCE = 1e-9
r"""How far a step may break a bound or row, relative to the size of its terms: a bound
:math:`b` allows :math:`10^{-9} \max(1, |b|)`, a row :math:`m^\top \Delta q \lessgtr v` allows
:math:`10^{-9} \max(1, |v|, \sum_j |m_j \Delta q_j|)` [rad or m, or the row's unit]."""

OPTIMALITY_TOLERANCE = 1e-6
r"""How far the stationarity :math:`H \Delta q + c + M_{eq}^\top y + M_{in}^\top z + \mu = 0` may
fail, relative to the largest of its terms, on each degree of freedom, plus what a step
:data:`OPTIMUM_DISTANCE` away from the optimum changes it by, :math:`\max |H_{ij}|` times
that; with the multipliers' signs: :math:`\mu_j \ge 0` at an upper bound, :math:`\le 0` at a
lower one, 0 between; :math:`z \ge 0`, and 0 on a row that does not bind."""

OPTIMUM_DISTANCE = 1e-7
"""How far [rad or m, relative to ``max(1, |dq|)``] an accepted step may lie from the optimum:
a degree of freedom this near a bound counts as at it (interior-point backends stop short of
a binding bound by about their tolerance), a row this near its right-hand side binds."""


def broken(
    qp: QuadraticProgram, dq: np.ndarray, equality: np.ndarray | None, inequality: np.ndarray | None
) -> str | None:
    """What the step ``dq`` with the row multipliers ``equality`` and ``inequality`` breaks of
    the QP's bounds, rows or optimality conditions (tolerances above), or None if nothing."""
    if not np.isfinite(dq).all():
        return "non-finite step"
    below = qp.lower - dq - FEASIBILITY_TOLERANCE * np.maximum(1.0, np.abs(qp.lower))
    above = dq - qp.upper - FEASIBILITY_TOLERANCE * np.maximum(1.0, np.abs(qp.upper))
    excess = float(np.maximum(below, above).max(initial=-np.inf))
    if excess > 0.0:
        return f"a bound broken by {excess:.3g} beyond tolerance"
    slack = None
    for kind, rows in (("equality", qp.equality), ("inequality", qp.inequality)):
        if rows is None:
            continue
        terms = np.abs(rows.matrix) @ np.abs(dq)
        residual = rows.matrix @ dq - rows.vector
        size = np.maximum(np.maximum(1.0, np.abs(rows.vector)), terms)
        allowed = FEASIBILITY_TOLERANCE * size
        worst = np.abs(residual) if kind == "equality" else residual
        excess = float((worst - allowed).max(initial=-np.inf))
        if excess > 0.0:
            return f"an {kind} row broken by {float(worst.max()):.3g}"
        if kind == "inequality":
            slack = -residual <= OPTIMUM_DISTANCE * size
    return _not_optimal(qp, dq, equality, inequality, slack)


def _not_optimal(
    qp: QuadraticProgram,
    dq: np.ndarray,
    equality: np.ndarray | None,
    inequality: np.ndarray | None,
    binds: np.ndarray | None,
) -> str | None:
    """What breaks the optimality conditions at a feasible ``dq``, or None."""
    terms = [qp.hessian @ dq, qp.linear]
    for rows, values in ((qp.equality, equality), (qp.inequality, inequality)):
        if rows is not None and values is not None:
            terms.append(values @ rows.matrix)
    gradient = np.sum(terms, axis=0)
    size = np.max(np.abs(terms), axis=0)
    curvature = float(np.abs(qp.hessian).max(initial=0.0))
    allowed = OPTIMALITY_TOLERANCE * float(size.max(initial=0.0))
    allowed += OPTIMUM_DISTANCE * curvature + np.finfo(float).tiny
    near = OPTIMUM_DISTANCE * np.maximum(1.0, np.abs(dq))
    at_upper = qp.upper - dq <= near
    at_lower = dq - qp.lower <= near
    # The bounds' multipliers are mu = -gradient: >= 0 at an upper bound, <= 0 at a lower one,
    # 0 between; a fixed degree of freedom (at both) takes any.
    wrong = np.abs(gradient)
    wrong = np.where(at_upper, np.maximum(gradient, 0.0), wrong)
    wrong = np.where(at_lower, np.maximum(-gradient, 0.0), wrong)
    wrong[at_upper & at_lower] = 0.0
    worst = float(wrong.max(initial=0.0))
    if worst > allowed:
        return f"not a minimum: stationarity off by {worst:.3g} (tolerance {allowed:.3g})"
    if qp.inequality is not None and inequality is not None and binds is not None:
        scale = np.abs(qp.inequality.matrix).max(axis=1, initial=0.0)
        sign_or_slack = np.where(binds, np.maximum(-inequality, 0.0), np.abs(inequality))
        worst = float((sign_or_slack * scale).max(initial=0.0))
        if worst > allowed:
            return f"not a minimum: an inequality multiplier off by {worst:.3g}"
    return None
