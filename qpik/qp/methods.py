"""Ways to compute a step from a Problem, by name: the QP and the unconstrained textbook methods."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from ..exceptions import NoSolutionFound
from ..limits.limit import Equality
from .backends import backend
from .closed_form import dls, pinv, transpose
from .driver import qp
from .hierarchy import strict_qp
from .nullspace import nullspace
from .problem import Problem
from .types import Method, Solution, StepOptions

_RELAXATION_HALVINGS = 12
"""Bisection steps for the equalities' relaxation: alpha to within 2**-12 below the largest, and
at least 2**-12."""


def _qp_method(problem: Problem, options: StepOptions) -> Solution:
    r"""The QP; with several priority levels, one QP per level
    (:func:`qpik.qp.hierarchy.strict_qp`).

    If it has no solution and has equality rows :math:`M \Delta q = v` with :math:`v \ne 0` (a
    residual to correct, such as a mimic or weld broken at the start, that the speed limits do not
    let one step correct), the rows are relaxed to :math:`M \Delta q = \alpha v` with the
    largest :math:`\alpha \in (0, 1)` found by bisection, to within :math:`2^{-12}`, and the
    status says ``"optimal, equalities relaxed to alpha=..."``. Rows no :math:`\alpha \ge
    2^{-12}` satisfies (contradictory ones) raise the first :class:`NoSolutionFound`: a step that
    corrects nothing would hide them.
    """
    try:
        return _levels_qp(problem, options)
    except NoSolutionFound as error:
        if problem.equality is None or not np.any(problem.equality.vector):
            raise
        return _relaxed(problem, problem.equality, options, error)


def _relaxed(
    problem: Problem, equality: Equality, options: StepOptions, error: NoSolutionFound
) -> Solution:
    """The QP with its equality right-hand sides scaled by the largest alpha found feasible."""

    def scaled(alpha: float) -> Solution | None:
        rows = equality._replace(vector=alpha * equality.vector)
        try:
            return _levels_qp(dataclasses.replace(problem, equality=rows), options)
        except NoSolutionFound:
            return None

    best, low, high = None, 0.0, 1.0
    for _ in range(_RELAXATION_HALVINGS):
        middle = 0.5 * (low + high)
        found = scaled(middle)
        if found is None:
            high = middle
        else:
            low, best = middle, found
    if best is None:
        raise error
    return best._replace(status=f"{best.status}, equalities relaxed to alpha={low:g}")


def _levels_qp(problem: Problem, options: StepOptions) -> Solution:
    if problem.levels:
        settings = backend(options.solver).level_options
        return strict_qp(problem, lambda level: qp(level, options.solver, settings))
    return qp(problem, options.solver)


def _closed_form(step: Callable[[Problem, StepOptions], np.ndarray]) -> Method:
    """A method that ignores the limits: its step, checked finite."""

    def solve(problem: Problem, options: StepOptions) -> Solution:
        dq = step(problem, options)
        if not np.all(np.isfinite(dq)):
            raise NoSolutionFound(problem, options.method, "non-finite step")
        return Solution(dq, "closed form")

    return Method(solve, sees_limits=False)


METHODS: dict[str, Method] = {
    "qp": Method(_qp_method, sees_limits=True),
    "dls": _closed_form(lambda problem, options: dls(problem)),
    "pinv": _closed_form(lambda problem, options: pinv(problem)),
    "transpose": _closed_form(lambda problem, options: transpose(problem, options.gamma)),
    "nullspace": _closed_form(lambda problem, options: nullspace(problem)),
}
"""The methods :func:`qpik.step` accepts, by name. "qp" solves priority levels lexicographically
(:mod:`qpik.qp.hierarchy`) and "nullspace" by null-space projection
(:mod:`qpik.qp.nullspace`); "dls", "pinv" and "transpose" weigh every task together, whatever
its priority."""
