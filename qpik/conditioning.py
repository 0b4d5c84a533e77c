"""Conditioning: the step's QP rescaled so that backends see numbers near 1, same minimizer."""

from __future__ import annotations

from typing import NamedTuple, TypeVar

import numpy as np

from .limits.limit import Equality, Inequality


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
    multiplier is its scaled row's times :math:`r_i`.

    Attributes:
        columns: :math:`D` ``(n,)``, the diagonal of the change of variables.
        equality_rows: :math:`r` of the equality rows ``(k,)``, or None.
        inequality_rows: :math:`r` of the inequality rows ``(k,)``, or None.
    """

    columns: np.ndarray
    equality_rows: np.ndarray | None
    inequality_rows: np.ndarray | None


def condition(qp: QuadraticProgram) -> tuple[QuadraticProgram, Scaling]:
    r"""The same QP in the variables :math:`x = D^{-1} \Delta q`, with each row rescaled.

    :math:`D_{jj} = 1 / \sqrt{H_{jj}}` (1 where :math:`H_{jj} = 0`) makes the new Hessian
    :math:`D H D` unit on its diagonal, and the new objective is
    :math:`\tfrac12 x^\top (DHD) x + (Dc)^\top x`, the old one at :math:`\Delta q = Dx`; the
    bounds become :math:`lower / D \le x \le upper / D`. Each row :math:`m_i^\top \Delta q
    \lessgtr v_i` becomes :math:`r_i m_i^\top D x \lessgtr r_i v_i` with
    :math:`r_i = 1 / \max_j |m_{ij} D_{jj}|` (1 for a zero row). Every change is a positive
    rescaling, so the feasible set and the minimizer are those of the original QP, while a
    backend's absolute tolerances now act on numbers near 1: pose costs of 1e7 otherwise put
    :math:`H` near 1e15, and both feasibility and optimality tests lose their meaning.
    """
    diagonal = qp.hessian.diagonal()
    columns = np.ones_like(diagonal)
    np.divide(1.0, np.sqrt(diagonal), out=columns, where=diagonal > 0.0)
    hessian = qp.hessian * columns[:, None]
    hessian *= columns
    equality, equality_rows = _scaled_rows(qp.equality, columns)
    inequality, inequality_rows = _scaled_rows(qp.inequality, columns)
    conditioned = QuadraticProgram(
        hessian, qp.linear * columns, qp.lower / columns, qp.upper / columns, equality, inequality
    )
    return conditioned, Scaling(columns, equality_rows, inequality_rows)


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
