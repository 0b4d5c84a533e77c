"""Problem: the tasks and limits of one step, assembled into one regularized least-squares QP."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from ..configuration import Configuration
from ..exceptions import InvalidParameter
from ..limits.limit import Bounds, Equality, Inequality, Limit
from ..tasks.task import Residual, Task
from .damping import AdaptiveDamping
from .protocol import checked_bounds, checked_residual, checked_rows, trusted


@dataclass(frozen=True, eq=False, slots=True)
class Problem:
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
        damping: :math:`\lambda` (its square enters the cost), the tasks' ``lm_damping`` terms
            included (:func:`lm_term`).
        lower: ``(nv,)``, the tightest lower bound of all limits, ``-inf`` where none.
        upper: ``(nv,)``, likewise, ``+inf`` where none.
        bounds: Each limit's own bounds (None for a limit without any), in the limits' order.
        equality: The limits' equality rows stacked, or None if no limit gives any.
        inequality: The limits' inequality rows stacked, or None if no limit gives any.
        limit_names: Each limit's :attr:`Limit.name`, in the limits' order (as ``bounds``).
        equality_sources: For each stacked equality row, the name of the limit that gave it and
            the row's label.
        inequality_sources: Likewise for the inequality rows.
        levels: The rows of ``jacobian`` and ``target`` of each priority level, highest level
            first, when the tasks have several levels (:attr:`Task.priority`); empty when they
            share one, and then the problem is the weighted QP above. With levels, the "qp"
            method solves them lexicographically (:mod:`qpik.qp.hierarchy`).
    """

    jacobian: np.ndarray
    target: np.ndarray
    damping: float
    lower: np.ndarray
    upper: np.ndarray
    bounds: tuple[Bounds | None, ...] = ()
    equality: Equality | None = None
    inequality: Inequality | None = None
    limit_names: tuple[str, ...] = ()
    equality_sources: tuple[tuple[str, str], ...] = ()
    inequality_sources: tuple[tuple[str, str], ...] = ()
    levels: tuple[np.ndarray, ...] = ()
    _hessian: np.ndarray | None = field(default=None, init=False, repr=False)
    _linear: np.ndarray | None = field(default=None, init=False, repr=False)

    @property
    def hessian(self) -> np.ndarray:
        r""":math:`H = A^\top A + \lambda^2 I` ``(nv, nv)``, computed once."""
        hessian = self._hessian
        if hessian is None:
            hessian = np.dot(self.jacobian.T, self.jacobian)
            diagonal = hessian.ravel()[:: hessian.shape[0] + 1]  # a view: hessian is contiguous
            diagonal += self.damping * self.damping
            object.__setattr__(self, "_hessian", hessian)  # a cache on a frozen problem
        return hessian

    @property
    def linear(self) -> np.ndarray:
        r""":math:`c = -A^\top b` ``(nv,)``, computed once."""
        linear = self._linear
        if linear is None:
            linear = self.target @ self.jacobian
            np.negative(linear, out=linear)
            object.__setattr__(self, "_linear", linear)
        return linear

    def bound_multipliers(
        self,
        dq: np.ndarray,
        equality_multipliers: np.ndarray | None,
        inequality_multipliers: np.ndarray | None,
    ) -> np.ndarray:
        r"""The bounds' multipliers ``(nv,)`` at ``dq``, from stationarity of the Lagrangian,
        :math:`\mu = -(H \Delta q + c + M_{eq}^\top y + M_{in}^\top z)`, with :math:`y, z`
        the rows' multipliers (left out where None)."""
        gradient = self.hessian @ dq + self.linear
        for block, values in (
            (self.equality, equality_multipliers),
            (self.inequality, inequality_multipliers),
        ):
            if block is not None and values is not None:
                gradient += values @ block.matrix
        return -gradient


def build_problem(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    dt: float,
    damping: float | AdaptiveDamping,
) -> tuple[Problem, tuple[np.ndarray, ...]]:
    """Assemble the step's QP from ``config``; also return each task's unweighted error.

    An :class:`AdaptiveDamping` is evaluated on the goal tasks' Jacobian to give this step's λ;
    the tasks' Levenberg-Marquardt terms then add to its square (:func:`lm_term`).
    """
    if not tasks:
        raise InvalidParameter("a step needs at least one task")
    nv = config.model.nv
    residuals = [_residual(task, config, nv) for task in tasks]
    if len(residuals) == 1:
        jacobian, target = residuals[0].jacobian, residuals[0].target
    else:
        jacobian = np.concatenate([r.jacobian for r in residuals])
        target = np.concatenate([r.target for r in residuals])
    if isinstance(damping, AdaptiveDamping):
        damping = damping(goal_jacobian(config, tasks, residuals))
    lm = lm_term(tasks, residuals)
    if lm > 0.0:
        damping = math.sqrt(damping * damping + lm)
    lower, upper = _unbounded(nv)
    bounds: list[Bounds | None] = []
    equalities: list[tuple[Equality, str]] = []
    inequalities: list[tuple[Inequality, str]] = []
    for limit in limits:
        box, equality, inequality = _limit_outputs(limit, config, dt, nv)
        if box is not None:
            _intersect(lower, upper, box)
        bounds.append(box)
        if equality is not None and len(equality.vector):
            equalities.append((equality, limit.name))
        if inequality is not None and len(inequality.vector):
            inequalities.append((inequality, limit.name))
    seen_lower, seen_upper = lower.view(), upper.view()  # what yielding limits read
    seen_lower.flags.writeable = seen_upper.flags.writeable = False
    for index, limit in enumerate(limits):  # the bounds that give way to the others'
        box = _yielding_bounds(limit, config, dt, seen_lower, seen_upper)
        if box is not None:
            _intersect(lower, upper, box)
            bounds[index] = box
    stacked_equality, equality_sources = _stack(equalities, Equality)
    stacked_inequality, inequality_sources = _stack(inequalities, Inequality)
    restoring = _restoring(inequalities)
    if stacked_inequality is not None and restoring is not None:
        stacked_inequality = stacked_inequality._replace(restoring=restoring)
    problem = Problem(
        jacobian,
        target,
        damping,
        lower,
        upper,
        tuple(bounds),
        stacked_equality,
        stacked_inequality,
        tuple(limit.name for limit in limits),
        equality_sources,
        inequality_sources,
        priority_levels([task.priority for task in tasks], [len(r.target) for r in residuals]),
    )
    return problem, tuple(r.error for r in residuals)


def lm_term(tasks: Sequence[Task], residuals: Sequence[Residual]) -> float:
    r""":math:`\sum_i \mu_i`, :math:`\mu_i = \text{lm\_damping}_i \|b_i\|^2` with
    :math:`b_i = W_i g_i e_i` (:attr:`Task.lm_damping`, mink's Levenberg-Marquardt term): what
    the tasks add to the step's :math:`\lambda^2`."""
    lm = 0.0
    for task, residual in zip(tasks, residuals, strict=True):
        if task.lm_damping:
            target = residual.target
            lm += task.lm_damping * float(target @ target)
    return lm


def priority_levels(priorities: Sequence[int], sizes: Sequence[int]) -> tuple[np.ndarray, ...]:
    """The stacked rows of each priority level, highest (lowest number) first, of tasks with
    these ``priorities`` and numbers of rows (``sizes``); empty for one level. The tasks' rows
    are stacked in their given order, so a level's rows need not be contiguous."""
    if len(set(priorities)) < 2:
        return ()
    ends = np.cumsum(sizes)
    spans = [np.arange(end - size, end) for end, size in zip(ends, sizes, strict=True)]
    return tuple(
        np.concatenate([s for s, p in zip(spans, priorities, strict=True) if p == level])
        for level in sorted(set(priorities))
    )


def _residual(task: Task, config: Configuration, nv: int) -> Residual:
    """A task's residual, checked (:mod:`qpik.qp.protocol`) unless it is a built-in."""
    residual = task.residual(config)
    return residual if trusted(task) else checked_residual(type(task).__name__, residual, nv)


def _intersect(lower: np.ndarray, upper: np.ndarray, box: Bounds) -> None:
    """``lower``, ``upper`` ``(nv,)`` tightened in place to a limit's ``box``."""
    dofs = box.dofs
    if isinstance(dofs, slice):
        np.maximum(lower[dofs], box.lower, out=lower[dofs])
        np.minimum(upper[dofs], box.upper, out=upper[dofs])
    else:
        lower[dofs] = np.maximum(lower[dofs], box.lower)
        upper[dofs] = np.minimum(upper[dofs], box.upper)


def _yielding_bounds(
    limit: Limit, config: Configuration, dt: float, lower: np.ndarray, upper: np.ndarray
) -> Bounds | None:
    """A limit's bounds that give way to the box ``lower``, ``upper`` of the others, checked
    (:mod:`qpik.qp.protocol`) unless it is a built-in."""
    box = limit.yielding_bounds(config, dt, lower, upper)
    if box is None or trusted(limit):
        return box
    return checked_bounds(limit.name, box, config.model.nv, meets=(lower, upper))


def _limit_outputs(
    limit: Limit, config: Configuration, dt: float, nv: int
) -> tuple[Bounds | None, Equality | None, Inequality | None]:
    """A limit's bounds and rows, checked (:mod:`qpik.qp.protocol`) unless it is a built-in."""
    box, equality, inequality = (
        limit.bounds(config, dt),
        limit.equality(config, dt),
        limit.inequality(config, dt),
    )
    if trusted(limit):
        return box, equality, inequality
    name = limit.name
    return (
        checked_bounds(name, box, nv),
        checked_rows(name, equality, nv, Equality),
        checked_rows(name, inequality, nv, Inequality),
    )


def goal_jacobian(
    config: Configuration, tasks: Sequence[Task], residuals: Sequence[Residual]
) -> np.ndarray:
    """The weighted Jacobian rows ``(k, nv)`` of the tasks that set a goal (a ``goal_error``)."""
    rows = [
        r.jacobian
        for task, r in zip(tasks, residuals, strict=True)
        if task.goal_error(config) is not None
    ]
    return np.concatenate(rows) if rows else np.zeros((0, config.model.nv))


def _stack(
    blocks: Sequence[tuple[_Rows, str]], kind: type[_Rows]
) -> tuple[_Rows | None, tuple[tuple[str, str], ...]]:
    """The limits' rows of one kind stacked, with (limit name, row label) per row."""
    if not blocks:
        return None, ()
    sources = tuple(
        (name, block.labels[i] if block.labels else str(i))
        for block, name in blocks
        for i in range(len(block.vector))
    )
    if len(blocks) == 1:
        block = blocks[0][0]
        return kind(block.matrix, block.vector), sources
    matrix = np.concatenate([block.matrix for block, _ in blocks])
    vector = np.concatenate([block.vector for block, _ in blocks])
    return kind(matrix, vector), sources


def _restoring(blocks: Sequence[tuple[Inequality, str]]) -> np.ndarray | None:
    """The stacked rows' :attr:`Inequality.restoring` (0 on rows without), or None if no block
    declares any; each declared one is ``(k,)`` (:func:`qpik.qp.protocol.checked_rows`)."""
    if all(block.restoring is None for block, _ in blocks):
        return None
    return np.concatenate(
        [
            np.zeros(len(block.vector)) if block.restoring is None else np.asarray(block.restoring)
            for block, _ in blocks
        ]
    )


def relaxed(problem: Problem) -> tuple[Problem, tuple[tuple[str, str], ...]] | None:
    r"""``problem`` with its restoring rows that ask for motion (:attr:`Inequality.restoring`,
    a vector below 0) relaxed to "no further out", :math:`v = 0`, which :math:`\Delta q = 0`
    satisfies, and the (limit name, row label) of each; None when it has no such row."""
    rows = problem.inequality
    if rows is None or rows.restoring is None:
        return None
    relax = (np.asarray(rows.restoring) > 0.0) & (rows.vector < 0.0)
    if not relax.any():
        return None
    vector = np.where(relax, 0.0, rows.vector)
    sources = tuple(s for s, r in zip(problem.inequality_sources, relax, strict=True) if r)
    inequality = Inequality(rows.matrix, vector, None, rows.restoring)
    return dataclasses.replace(problem, inequality=inequality), sources


_Rows = TypeVar("_Rows", Equality, Inequality)

_UNBOUNDED: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _unbounded(nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Fresh ``-inf`` and ``+inf`` vectors ``(nv,)``, copied from a cached pair."""
    if nv not in _UNBOUNDED:
        _UNBOUNDED[nv] = (np.full(nv, -np.inf), np.full(nv, np.inf))
    lower, upper = _UNBOUNDED[nv]
    return lower.copy(), upper.copy()
