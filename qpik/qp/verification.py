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
fail, relative to the largest of its terms, plus what a step :data:`OPTIMUM_DISTANCE` away
from the optimum changes it by, :math:`\max |H_{ij}|` times that; with the multipliers'
signs: :math:`\mu_j \ge 0` at an upper bound, :math:`\le 0` at a lower one, 0 between;
:math:`z \ge 0`, and 0 on a row that does not bind."""

OPTIMUM_DISTANCE = 1e-7
"""How far [rad or m, relative to ``max(1, |dq|)``] an accepted step may lie from the optimum:
a degree of freedom this near a bound counts as at it (interior-point backends stop short of
a binding bound by about their tolerance), a row this near its right-hand side binds."""


def broken(
    qp: QuadraticProgram,
    dq: np.ndarray,
    equality: np.ndarray | None,
    inequality: np.ndarray | None,
    optimality: bool = True,
) -> str | None:
    """What the step ``dq`` with the row multipliers ``equality`` and ``inequality`` breaks of
    the QP's bounds, rows and (if ``optimality``) optimality conditions, under the tolerances
    above; None if nothing."""
    room_up, room_down = qp.upper - dq, dq - qp.lower
    if (
        not min(room_up.min(initial=np.inf), room_down.min(initial=np.inf))
        >= -FEASIBILITY_TOLERANCE
    ):  # NaN too
        fault = _outside_bounds(qp, dq)
        if fault is not None:
            return fault
    gradient, size, binds = qp.linear, 0.0, None
    if optimality:
        gradient = qp.hessian @ dq
        size = max(
            float(np.abs(gradient).max(initial=0.0)), float(np.abs(qp.linear).max(initial=0.0))
        )
        gradient += qp.linear
    for kind, rows, values in (
        ("equality", qp.equality, equality),
        ("inequality", qp.inequality, inequality),
    ):
        if rows is None:
            continue
        residual = rows.matrix @ dq - rows.vector
        allowed = FEASIBILITY_TOLERANCE * np.maximum(
            np.maximum(1.0, np.abs(rows.vector)), np.abs(rows.matrix) @ np.abs(dq)
        )
        worst = np.abs(residual) if kind == "equality" else residual
        if (worst > allowed).any():
            return f"an {kind} row broken by {float(worst.max()):.3g}"
        if optimality and values is not None:
            push = values @ rows.matrix
            size = max(size, float(np.abs(push).max(initial=0.0)))
            gradient += push
        if kind == "inequality":
            binds = -residual <= OPTIMUM_DISTANCE * allowed / FEASIBILITY_TOLERANCE
    if not optimality:
        return None
    return _not_minimum(qp, dq, gradient, size, (room_up, room_down), inequality, binds)


def _outside_bounds(qp: QuadraticProgram, dq: np.ndarray) -> str | None:
    """How far ``dq`` breaks a bound relative to ``max(1, |bound|)``, or None within
    :data:`FEASIBILITY_TOLERANCE`."""
    if not np.isfinite(dq).all():
        return "non-finite step"
    size = np.maximum(1.0, np.maximum(np.abs(qp.lower), np.abs(qp.upper)))
    excess = float((np.maximum(qp.lower - dq, dq - qp.upper) / size).max())
    if excess > FEASIBILITY_TOLERANCE:
        return f"a bound broken by {excess:.3g} (relative to max(1, |bound|))"
    return None


def _not_minimum(
    qp: QuadraticProgram,
    dq: np.ndarray,
    gradient: np.ndarray,
    size: float,
    rooms: tuple[np.ndarray, np.ndarray],
    inequality: np.ndarray | None,
    binds: np.ndarray | None,
) -> str | None:
    """What breaks the optimality conditions at a feasible ``dq`` with the Lagrangian's
    ``gradient`` (whose largest term is ``size``) and the ``rooms`` left to the upper and lower
    bounds, or None."""
    curvature = float(qp.hessian.diagonal().max(initial=0.0))  # >= every |H_ij|: H is semidefinite
    allowed = OPTIMALITY_TOLERANCE * size + OPTIMUM_DISTANCE * curvature + np.finfo(float).tiny
    near = OPTIMUM_DISTANCE * max(1.0, float(np.abs(dq).max(initial=0.0)))
    # The bounds' multipliers are mu = -gradient: >= 0 at an upper bound, <= 0 at a lower one,
    # 0 between; a fixed degree of freedom (at both) takes any.
    wrong = ((gradient < -allowed) & (rooms[0] > near)) | ((gradient > allowed) & (rooms[1] > near))
    if wrong.any():
        worst = float(np.abs(gradient[wrong]).max())
        return f"not a minimum: stationarity off by {worst:.3g} (tolerance {allowed:.3g})"
    if inequality is not None and binds is not None and qp.inequality is not None:
        scale = np.abs(qp.inequality.matrix).max(axis=1, initial=0.0)
        sign_or_slack = np.where(binds, np.maximum(-inequality, 0.0), np.abs(inequality))
        worst = float((sign_or_slack * scale).max(initial=0.0))
        if worst > allowed:
            return f"not a minimum: an inequality multiplier off by {worst:.3g}"
    return None
