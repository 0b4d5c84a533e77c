"""Ways to compute a step from a Problem, by name: the QP and the unconstrained textbook methods."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..exceptions import NoSolutionFound
from .backends import backend
from .closed_form import dls, pinv, transpose
from .driver import qp
from .hierarchy import strict_qp
from .nullspace import nullspace
from .problem import Problem
from .types import Method, Solution, StepOptions


def _qp_method(problem: Problem, options: StepOptions) -> Solution:
    """The QP; with several priority levels, one QP per level
    (:func:`qpik.qp.hierarchy.strict_qp`)."""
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
