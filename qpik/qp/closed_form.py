"""The unconstrained textbook steps: closed-form DLS, the pseudoinverse, the Jacobian transpose."""

from __future__ import annotations

import numpy as np

from ..exceptions import NoSolutionFound
from .problem import Problem


def dls(problem: Problem) -> np.ndarray:
    r"""Closed-form DLS :math:`A^\top (A A^\top + \lambda^2 I)^{-1} b`, limits ignored.

    Solved in the smaller of the task space and the joint space (the same step when
    :math:`\lambda > 0`).
    """
    jacobian, target, damping = problem.jacobian, problem.target, problem.damping
    m, nv = jacobian.shape
    if m <= nv:
        gram = jacobian @ jacobian.T + damping**2 * np.eye(m)
        return jacobian.T @ _solve_symmetric(problem, gram, target)
    return _solve_symmetric(problem, problem.hessian, -problem.linear)


def pinv(problem: Problem) -> np.ndarray:
    r"""Pseudoinverse step :math:`A^+ b` (minimum-norm least squares by SVD), limits ignored."""
    return np.linalg.lstsq(problem.jacobian, problem.target, rcond=None)[0]


def transpose(problem: Problem, gamma: float | None = None) -> np.ndarray:
    r"""Jacobian-transpose step :math:`\gamma A^\top b`, limits ignored.

    With ``gamma=None`` it takes the step length that best reduces the linearised error,
    :math:`\gamma = \langle b, A A^\top b\rangle / \|A A^\top b\|^2` (Buss, 2004).
    """
    direction = problem.jacobian.T @ problem.target
    if gamma is None:
        image = problem.jacobian @ direction
        norm = float(image @ image)
        gamma = float(problem.target @ image) / norm if norm > 0.0 else 0.0
    return gamma * direction


def _solve_symmetric(problem: Problem, matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(matrix, vector)
    except np.linalg.LinAlgError as error:
        status = (
            f"singular system: damping {problem.damping:g} does not regularize it; "
            "use a larger damping (or method='pinv')"
        )
        raise NoSolutionFound(problem, "dls", status) from error
