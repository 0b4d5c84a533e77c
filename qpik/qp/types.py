"""What a method takes and returns: the step's options, a solution, a step's record, a method."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .damping import AdaptiveDamping
from .problem import Problem


@dataclass(frozen=True, slots=True)
class StepOptions:
    r"""How a step is computed, checked once by :func:`qpik.step` or :func:`qpik.solve`.

    Attributes:
        dt: Timestep [s].
        damping: :math:`\lambda \ge 0`, or an :class:`AdaptiveDamping` law.
        method: A name in :data:`qpik.qp.methods.METHODS`.
        solver: QP backend of "qp", by its qpsolvers name (:mod:`qpik.qp.backends`).
        gamma: Step length of "transpose", or None for the best one.
    """

    dt: float
    damping: float | AdaptiveDamping
    method: str
    solver: str
    gamma: float | None


class Solution(NamedTuple):
    """What a method returns.

    Attributes:
        dq: The step ``(nv,)``.
        status: "optimal" for the QP, "closed form" for the unconstrained methods.
        equality_multipliers: The QP's Lagrange multipliers of ``problem.equality`` (its rows'
            order), None for the unconstrained methods or without equality rows.
        inequality_multipliers: Likewise for ``problem.inequality``; each >= 0.
        bound_multipliers: The bounds' multipliers ``(nv,)`` where the method worked them out
            itself (a hierarchy's last level, see :func:`qpik.qp.hierarchy.strict_qp`); None where
            they follow from the problem's stationarity (:meth:`Problem.bound_multipliers`).
    """

    dq: np.ndarray
    status: str
    equality_multipliers: np.ndarray | None = None
    inequality_multipliers: np.ndarray | None = None
    bound_multipliers: np.ndarray | None = None


class StepRecord(NamedTuple):
    """A step's problem and its method's solution, held by value: what the Python path keeps,
    and what a compiled step becomes when it is pickled or copied (it then leaves its plan)."""

    problem: Problem
    solution: Solution


class Method(NamedTuple):
    """A way to compute a step.

    Attributes:
        solve: ``solve(problem, options) -> Solution``.
        sees_limits: Whether the method respects the problem's bounds and rows; the others
            ignore them, and their results say so.
    """

    solve: Callable[[Problem, StepOptions], Solution]
    sees_limits: bool
