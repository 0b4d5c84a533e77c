"""Problem: the tasks and limits of one step, assembled into one regularized least-squares QP."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .configuration import Configuration
from .exceptions import InvalidParameter
from .limits.limit import Equality, Inequality, Limit
from .tasks.task import Task


class Problem(NamedTuple):
    r"""One differential-IK step as a QP.

    .. math::

        \min_{\Delta q}\ \tfrac12 \|A \Delta q - b\|^2 + \tfrac12 \lambda^2 \|\Delta q\|^2
        \quad \text{s.t.} \quad lower \le \Delta q \le upper,\quad
        M_{eq} \Delta q = v_{eq},\quad M_{in} \Delta q \le v_{in},

    with :math:`M, v` the ``matrix`` and ``vector`` of ``equality`` and ``inequality`` (each
    left out when None). The objective is :math:`\tfrac12 \Delta q^\top H \Delta q + c^\top
    \Delta q` (plus a constant) with :math:`H = A^\top A + \lambda^2 I` and :math:`c = -A^\top b`.

    Attributes:
        jacobian: :math:`A`, the tasks' weighted Jacobians stacked ``(m, nv)``.
        target: :math:`b`, their weighted, gained errors stacked ``(m,)``.
        damping: :math:`\lambda` (its square enters the cost).
        lower: ``(nv,)``, ``-inf`` where no limit bounds a degree of freedom.
        upper: ``(nv,)``, ``+inf`` where unbounded.
        lower_limit: ``(nv,)`` index into the limits of the one that set ``lower``, -1 if none.
        upper_limit: ``(nv,)`` likewise for ``upper``.
        equality: The limits' equality rows stacked, or None if no limit gives any.
        inequality: The limits' inequality rows stacked, or None if no limit gives any.
    """

    jacobian: np.ndarray
    target: np.ndarray
    damping: float
    lower: np.ndarray
    upper: np.ndarray
    lower_limit: np.ndarray
    upper_limit: np.ndarray
    equality: Equality | None = None
    inequality: Inequality | None = None

    @property
    def hessian(self) -> np.ndarray:
        r""":math:`H = A^\top A + \lambda^2 I` ``(nv, nv)``."""
        hessian = self.jacobian.T @ self.jacobian
        hessian[np.diag_indices_from(hessian)] += self.damping**2
        return hessian

    @property
    def linear(self) -> np.ndarray:
        r""":math:`c = -A^\top b` ``(nv,)``."""
        return -(self.jacobian.T @ self.target)


def build_problem(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    dt: float,
    damping: float,
) -> tuple[Problem, tuple[np.ndarray, ...]]:
    """Assemble the step's QP from ``config``; also return each task's unweighted error."""
    if not tasks:
        raise InvalidParameter("a step needs at least one task")
    residuals = [task.residual(config) for task in tasks]
    jacobian = np.vstack([r.jacobian for r in residuals])
    target = np.concatenate([r.target for r in residuals])
    nv = config.model.nv
    lower, upper = np.full(nv, -np.inf), np.full(nv, np.inf)
    lower_limit, upper_limit = np.full(nv, -1), np.full(nv, -1)
    equalities, inequalities = [], []
    for index, limit in enumerate(limits):
        bounds = limit.bounds(config, dt)
        if bounds is not None:
            dofs, low, high = bounds
            tighter = low > lower[dofs]
            lower[dofs[tighter]] = low[tighter]
            lower_limit[dofs[tighter]] = index
            tighter = high < upper[dofs]
            upper[dofs[tighter]] = high[tighter]
            upper_limit[dofs[tighter]] = index
        equality = limit.equality(config, dt)
        if equality is not None and len(equality.vector):
            equalities.append(equality)
        inequality = limit.inequality(config, dt)
        if inequality is not None and len(inequality.vector):
            inequalities.append(inequality)
    problem = Problem(
        jacobian,
        target,
        damping,
        lower,
        upper,
        lower_limit,
        upper_limit,
        Equality(*_stack(equalities)) if equalities else None,
        Inequality(*_stack(inequalities)) if inequalities else None,
    )
    return problem, tuple(r.error for r in residuals)


def _stack(rows: Sequence[Equality | Inequality]) -> tuple[np.ndarray, np.ndarray]:
    return np.vstack([r.matrix for r in rows]), np.concatenate([r.vector for r in rows])
