r"""Strict task priorities: one QP per priority level, each holding what the levels above achieved.

Level :math:`k` (highest first, :attr:`Problem.levels`) solves

.. math::

    \Delta q_k = \arg\min_{\Delta q}\ \tfrac12 \|A_k \Delta q - b_k\|^2
        + \tfrac12 \lambda^2 \|\Delta q\|^2
    \quad \text{s.t.} \quad \text{the limits},\quad
    A_j \Delta q = A_j \Delta q_{k-1} \ \ (j < k),

with :math:`A_k, b_k` the weighted rows of the level's tasks, and the step is that of the last
level. Holding :math:`A_j \Delta q` holds each higher level's residual :math:`A_j \Delta q - b_j`
exactly, and leaves the lower levels the null space of the rows above (within the limits).

Damping: every level carries the same :math:`\tfrac12 \lambda^2 \|\Delta q\|^2`, so each level is
a damped least squares of its own tasks in the freedom left to it and stays bounded near its
singularities. It also makes each level help the next: :math:`\Delta q_{k-1}` is feasible for
level :math:`k` and is its smallest feasible step (level :math:`k-1`'s own objective is constant
on level :math:`k`'s feasible set but for :math:`\|\Delta q\|^2`), so level :math:`k`'s residual
is never worse than with :math:`\Delta q_{k-1}`.

A level that cannot be met is met in the least-squares sense; as :math:`\Delta q = 0` satisfies the
limits and every step so far satisfies the holds, no level is ever infeasible because of a task.

Below the top level the holds are not passed to the backend as equality rows: the step is
:math:`\Delta q = \Delta q_{k-1} + Z z` with :math:`Z` an orthonormal basis of what the higher
levels leave free, and the level's QP is solved for :math:`z`, the bounds becoming rows
:math:`Z_i z \le upper_i - \Delta q_{k-1, i}` (and likewise below). At a step that saturates
speed limits, the held rows and the bounds active there are often linearly dependent, and with
them as equality rows daqp and proxqp called feasible levels infeasible and quadprog and osqp
found no solution (on the floating-base scenario ``tasks/quad_panda_feet_first.toml``); in
:math:`z` there are no such equality rows.

The compiled core (``src/hierarchy.cpp``) runs these same steps for the built-in tasks and
limits with daqp, its bases from Eigen's SVD with the rank decisions made here.

What a step determines: any orthonormal :math:`Z` gives the same levels, but not the same
rounding. With damping each level's minimizer is unique, and it moves with the rounding of the
levels above by up to that rounding over the smallest singular value of the rows binding it (bound
rows :math:`Z_i` nearly dependent, 1.9e-5 on ``tasks/humanoid_feet_first.toml``): its steps move
by up to 1.8e-9 when :math:`Z` is rotated. At damping 0 a level with fewer rows than the freedom
left to it has a set of minimizers, which share its residual and objective, but the step clipped
after :data:`MARGIN` depends on which by up to that margin per degree of freedom and level: the
held residuals by up to 6e-10 there, the step by 4e-9. So the compiled and the Python steps are
held together to 1e-8 (``tests/test_compiled.py``), and what is unique, each level's objective, to
what the backends' tolerance leaves (``tests/test_priorities.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..limits.limit import Equality, Inequality
from .problem import Problem
from .types import Solution

MARGIN = 1e-9
"""Slack [rad or m] added to the bounds' rows of a level below the top. Where the higher levels
pin a direction between two bounds, this leaves the backend a sliver to work in (osqp failed to
converge without it); the step is then clipped into the bounds, which moves it by at most this."""

RANK_TOLERANCE = 1e-10
"""Singular values below this, relative to the largest, count as zero when the rows of the
higher levels are reduced to an orthonormal basis; a bound's row :math:`Z_i` shorter than this
is left out (the holds fix that degree of freedom)."""


class Reduced(NamedTuple):
    """One level's QP in the freedom :math:`z` the higher levels leave.

    Attributes:
        problem: The QP in :math:`z` ``(r,)``; its inequality rows are the limits' rows, then
            the upper bounds ``upper_dofs``, then the lower bounds ``lower_dofs``, as rows.
        basis: :math:`Z` ``(nv, r)``, orthonormal columns.
        upper_dofs: The degrees of freedom whose upper bound is a row, in the rows' order.
        lower_dofs: Likewise for the lower bounds.
    """

    problem: Problem
    basis: np.ndarray
    upper_dofs: np.ndarray
    lower_dofs: np.ndarray


def strict_qp(problem: Problem, solve: Callable[[Problem], Solution]) -> Solution:
    """Solve ``problem``'s priority levels in order, each with ``solve`` (a one-level QP).

    Returns:
        The step of the last level, with the multipliers of the limits' rows and of the bounds
        at the last level (so :func:`qpik.step.binding` names the limits that held it back).
    """
    levels = problem.levels
    top = level_problem(problem, levels[0])
    solution = solve(top)
    dq = solution.dq
    solution = solution._replace(
        bound_multipliers=top.bound_multipliers(
            dq, solution.equality_multipliers, solution.inequality_multipliers
        )
    )
    for k in range(1, len(levels)):
        basis = free_basis(problem, np.concatenate(levels[:k]))
        if not basis.shape[1]:
            break
        reduced = reduced_problem(problem, levels[k], dq, basis)
        solution = solve(reduced.problem)
        dq = np.clip(dq + basis @ solution.dq, problem.lower, problem.upper)
        solution = full_solution(problem, levels[k], reduced, solution, dq)
    return solution


def level_problem(problem: Problem, rows: np.ndarray) -> Problem:
    """The QP of the tasks' ``rows`` alone, with every limit."""
    return Problem(
        problem.jacobian[rows],
        problem.target[rows],
        problem.damping,
        problem.lower,
        problem.upper,
        problem.bounds,
        problem.equality,
        problem.inequality,
        problem.limit_names,
        problem.equality_sources,
        problem.inequality_sources,
    )


def free_basis(problem: Problem, rows: np.ndarray) -> np.ndarray:
    r""":math:`Z` ``(nv, r)``: an orthonormal basis of the steps that leave :math:`A \Delta q`
    of the tasks' ``rows`` unchanged, over the degrees of freedom that are not fixed (bounds
    that meet), and including every direction of the limits' equality rows (which hold on
    their own), so that those rows stay independent in :math:`z`."""
    free = problem.lower != problem.upper
    above = problem.jacobian[rows][:, free]
    scale = float(np.linalg.norm(above, 2)) if above.size else 0.0
    if problem.equality is not None:
        limits = row_basis(problem.equality.matrix[:, free])
        above = above - (above @ limits.T) @ limits
    held = row_basis(above, scale)
    _, _, right = np.linalg.svd(
        held if len(held) else np.zeros((1, int(free.sum()))), full_matrices=True
    )
    basis = np.zeros((problem.lower.size, int(free.sum()) - len(held)))
    basis[free] = right[len(held) :].T
    return basis


def reduced_problem(
    problem: Problem,
    rows: np.ndarray,
    dq: np.ndarray,
    basis: np.ndarray,
    margin: float = MARGIN,
) -> Reduced:
    r"""Level ``rows``' QP in :math:`z`, for :math:`\Delta q = dq + Z z`.

    Its cost is the level's, :math:`\tfrac12\|A Z z - (b - A\,dq)\|^2 + \tfrac12 \lambda^2
    \|z + Z^\top dq\|^2` (as :math:`\|Z z\| = \|z\|`): the rows :math:`\lambda I` are
    appended to its Jacobian, and its own damping is 0. ``margin`` [rad or m] is the slack of the
    bounds' rows; 0 gives the level's exact problem (the tests check a step's levels on it).
    """
    _, size = basis.shape
    jacobian = problem.jacobian[rows]
    damping = problem.damping
    long_enough = np.linalg.norm(basis, axis=1) > RANK_TOLERANCE
    upper_dofs = np.flatnonzero(long_enough & np.isfinite(problem.upper))
    lower_dofs = np.flatnonzero(long_enough & np.isfinite(problem.lower))
    matrices = [basis[upper_dofs], -basis[lower_dofs]]
    vectors = [(problem.upper - dq)[upper_dofs] + margin, (dq - problem.lower)[lower_dofs] + margin]
    if problem.inequality is not None:
        rows_in = problem.inequality
        matrices.insert(0, rows_in.matrix @ basis)
        vectors.insert(0, rows_in.vector - rows_in.matrix @ dq)
    matrix = np.concatenate(matrices)
    equality = problem.equality
    reduced = Problem(
        np.concatenate([jacobian @ basis, damping * np.eye(size)]),
        np.concatenate([problem.target[rows] - jacobian @ dq, -damping * (basis.T @ dq)]),
        0.0,
        np.full(size, -np.inf),
        np.full(size, np.inf),
        equality=None
        if equality is None
        else Equality(equality.matrix @ basis, equality.vector - equality.matrix @ dq),
        inequality=Inequality(matrix, np.concatenate(vectors)) if len(matrix) else None,
    )
    return Reduced(reduced, basis, upper_dofs, lower_dofs)


def full_solution(
    problem: Problem, rows: np.ndarray, reduced: Reduced, solution: Solution, dq: np.ndarray
) -> Solution:
    r"""The solution in :math:`\Delta q` of a level solved in :math:`z`: ``dq``, the limits'
    row multipliers, and the bounds' multipliers (> 0 at an upper bound, < 0 at a lower one;
    for a fixed degree of freedom from stationarity of the level's QP)."""
    rows_in = solution.inequality_multipliers
    limit_rows = 0 if problem.inequality is None else problem.inequality.vector.size
    bounds = np.zeros(problem.lower.size)
    inequality = None
    if rows_in is not None:
        inequality = rows_in[:limit_rows] if problem.inequality is not None else None
        upper = rows_in[limit_rows : limit_rows + len(reduced.upper_dofs)]
        lower = rows_in[limit_rows + len(reduced.upper_dofs) :]
        bounds[reduced.upper_dofs] += upper
        bounds[reduced.lower_dofs] -= lower
    fixed = problem.lower == problem.upper
    if fixed.any():
        level = level_problem(problem, rows)
        stationary = level.bound_multipliers(dq, solution.equality_multipliers, inequality)
        bounds[fixed] = stationary[fixed]
    return solution._replace(dq=dq, inequality_multipliers=inequality, bound_multipliers=bounds)


def row_basis(matrix: np.ndarray, scale: float | None = None) -> np.ndarray:
    """An orthonormal basis ``(r, n)`` of the row space of ``matrix`` ``(m, n)``: its right
    singular vectors whose singular values exceed :data:`RANK_TOLERANCE` times ``scale`` (by
    default the largest singular value)."""
    if not matrix.size:
        return np.zeros((0, matrix.shape[1]))
    _, values, right = np.linalg.svd(matrix, full_matrices=False)
    largest = values[0] if scale is None else scale
    return right[values > RANK_TOLERANCE * largest]
