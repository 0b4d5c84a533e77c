"""Conditioning: the step's QP rescaled so that backends see numbers near 1, same minimizer."""

from __future__ import annotations

from typing import NamedTuple, TypeVar

import numpy as np

from ..limits.limit import Equality, Inequality


class QuadraticProgram(NamedTuple):
    r"""A QP in the form the backends take:

    .. math::

        \min_x\ \tfrac12 x^\top H x + c^\top x \quad \text{s.t.} \quad
        lower \le x \le upper,\quad M_{eq} x = v_{eq},\quad M_{in} x \le v_{in}.

    Attributes:
        hessian: :math:`H` ``(n, n)``.
        linear: :math:`c` ``(n,)``.
        lower: ``(n,)``, ``-inf`` where unbounded.
        upper: ``(n,)``, ``+inf`` where unbounded.
        equality: The rows :math:`M_{eq}, v_{eq}`, or None.
        inequality: The rows :math:`M_{in}, v_{in}`, or None.
    """

    hessian: np.ndarray
    linear: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    equality: Equality | None
    inequality: Inequality | None


class Scaling(NamedTuple):
    r"""How a conditioned QP's solution maps back: :math:`\Delta q = D x`, and each row's
    multiplier is its scaled row's times :math:`\sigma r_i`.

    Attributes:
        columns: :math:`D` ``(n,)``, the diagonal of the change of variables.
        equality_rows: :math:`r` of the equality rows ``(k,)``, or None.
        inequality_rows: :math:`r` of the inequality rows ``(k,)``, or None.
        objective: :math:`\sigma`, by which the objective was divided.
    """

    columns: np.ndarray
    equality_rows: np.ndarray | None
    inequality_rows: np.ndarray | None
    objective: float


COLUMN_SCALES = (1e-8, 1e3)
r"""The range of :math:`D_{jj}`, so that each conditioned variable :math:`x_j = \Delta q_j /
D_{jj}` lies between 1e-3 and 1e8 times the step: a backend's tolerances are absolute, and act
on :math:`x`.

* 1e3 = :data:`qpik.qp.verification.FEASIBILITY_TOLERANCE` over daqp's primal tolerance (1e-12,
  :data:`qpik.qp.backends.daqp.BACKEND`): a bound overshot within daqp's tolerance on :math:`x` is
  overshot within verification's on :math:`\Delta q`. Unclipped, a degree of freedom whose
  curvature is round-off (the flange of a 7-DOF arm under a position-only task at damping 0,
  :math:`H_{jj} \approx 10^{-33}` against 0.1 elsewhere) was scaled by 1e16, its bounds fell
  below daqp's tolerance, and daqp's steps overshot them by 1e-8 to 5e3 of their size, which
  verification refused.
* 1e-8: at pose cost 1e16 (:math:`H_{jj} \approx 10^{32}`, :math:`x \approx 10^{16} \Delta q`)
  daqp called every (feasible) step infeasible, its tolerances below the round-off of such
  numbers; unclipped, it solved every step up to pose cost 1e10 (:math:`x \approx 10^{10}
  \Delta q`).
"""


def condition(qp: QuadraticProgram) -> tuple[QuadraticProgram, Scaling]:
    r"""The same QP in the variables :math:`x = D^{-1} \Delta q`, its objective divided by
    :math:`\sigma` and each row rescaled.

    :math:`D_{jj} = 1 / \sqrt{H_{jj}}`, clipped into :data:`COLUMN_SCALES` (the largest where
    :math:`H_{jj} = 0`), makes the new Hessian :math:`D H D / \sigma` unit on its diagonal wherever
    no clip applies, with :math:`\sigma` the largest diagonal entry of :math:`DHD` (1 unless
    clipped). The new objective is :math:`\tfrac12 x^\top (DHD/\sigma) x + (Dc/\sigma)^\top x`,
    the old one at :math:`\Delta q = Dx` divided by :math:`\sigma`; the bounds become
    :math:`lower / D \le x \le upper / D`. Each row :math:`m_i^\top \Delta q \lessgtr v_i`
    becomes :math:`r_i m_i^\top D x \lessgtr r_i v_i` with :math:`r_i = 1 / \max_j |m_{ij}
    D_{jj}|` (1 for a zero row). Every change is a positive rescaling, so the feasible set and the
    minimizer are those of the original QP, while a backend's absolute tolerances now act on
    numbers near 1: pose costs of 1e7 otherwise put :math:`H` near 1e15, and both feasibility
    and optimality tests lose their meaning.
    """
    diagonal = qp.hessian.diagonal()
    smallest, largest = COLUMN_SCALES
    columns = np.full_like(diagonal, largest)
    np.divide(1.0, np.sqrt(diagonal), out=columns, where=diagonal > 0.0)
    np.clip(columns, smallest, largest, out=columns)
    hessian = qp.hessian * columns[:, None]
    hessian *= columns
    objective = float(hessian.diagonal().max(initial=0.0)) or 1.0
    hessian /= objective
    equality, equality_rows = _scaled_rows(qp.equality, columns)
    inequality, inequality_rows = _scaled_rows(qp.inequality, columns)
    conditioned = QuadraticProgram(
        hessian,
        qp.linear * columns / objective,
        qp.lower / columns,
        qp.upper / columns,
        equality,
        inequality,
    )
    return conditioned, Scaling(columns, equality_rows, inequality_rows, objective)


_Rows = TypeVar("_Rows", Equality, Inequality)


def _scaled_rows(rows: _Rows | None, columns: np.ndarray) -> tuple[_Rows | None, np.ndarray | None]:
    if rows is None:
        return None, None
    matrix = rows.matrix * columns
    largest = np.abs(matrix).max(axis=1, initial=0.0)
    scale = np.ones_like(largest)
    np.divide(1.0, largest, out=scale, where=largest > 0.0)
    matrix *= scale[:, None]
    return type(rows)(matrix, rows.vector * scale), scale
