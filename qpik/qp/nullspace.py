r"""The classical task-priority step: pseudoinverses with null-space projection, limits ignored.

For levels :math:`k = 1, \dots, K` (highest first, :attr:`Problem.levels`) with weighted rows
:math:`A_k, b_k`, starting from :math:`\Delta q_0 = 0` and :math:`N_0 = I`
(Siciliano and Slotine, 1991, generalised to :math:`K` levels):

.. math::

    \Delta q_k = \Delta q_{k-1} + (A_k N_{k-1})^{+}_{\lambda}\,(b_k - A_k \Delta q_{k-1}),
    \qquad N_k = N_{k-1} - (A_k N_{k-1})^{+} (A_k N_{k-1}),

with :math:`X^{+}_{\lambda} = X^\top (X X^\top + \lambda^2 I)^{-1}` the damped pseudoinverse
(:math:`X^{+}` for :math:`\lambda = 0`). The projectors :math:`N_k` are exact, from undamped
pseudoinverses, so a lower level never moves a higher one's rows; the damping only bounds each
level's own step near its singularities. With one level it is closed-form DLS.
"""

from __future__ import annotations

import numpy as np

from .hierarchy import RANK_TOLERANCE
from .problem import Problem


def nullspace(problem: Problem) -> np.ndarray:
    """The task-priority step ``(nv,)`` of the module docstring, limits ignored."""
    jacobian, target, damping = problem.jacobian, problem.target, problem.damping
    nv = jacobian.shape[1]
    dq = np.zeros(nv)
    projector = np.eye(nv)
    for rows in problem.levels or (np.arange(len(target)),):
        projected = jacobian[rows] @ projector
        if not projected.size:
            continue
        left, values, right = np.linalg.svd(projected, full_matrices=False)
        rank = values > RANK_TOLERANCE * max(values[0], np.finfo(float).tiny)
        if damping > 0.0:
            gains = values / (values**2 + damping**2)
        else:
            gains = np.where(rank, 1.0 / np.where(rank, values, 1.0), 0.0)
        dq += right.T @ (gains * (left.T @ (target[rows] - jacobian[rows] @ dq)))
        projector -= right[rank].T @ right[rank]
    return dq
