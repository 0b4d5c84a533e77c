"""QP backends by name: one module per backend with its solve call, options and retry, each
imported when first used (qpsolvers too, which only the backends it drives need).

A new backend is a module here with a ``BACKEND`` and its name in :data:`TUNED`; any other
installed qpsolvers backend runs through :func:`qpik.qp.backends.qpsolvers.untuned` with its
defaults.
"""

from __future__ import annotations

import difflib
import importlib

from ...exceptions import InvalidParameter
from .base import Backend

DEFAULT = "daqp"
"""The default backend; a dependency of qpik, so installed wherever qpik is."""

TUNED = ("daqp", "quadprog", "osqp", "clarabel", "proxqp")
"""The backends with a module here (their tolerances, under which every one of them gives the
same step to 1e-6 or better); the tests run each that is installed."""


def backend(name: str) -> Backend:
    """The backend ``name``, its module imported on first use.

    Raises:
        InvalidParameter: if ``name`` is not installed (:func:`check_solver`).
    """
    check_solver(name)
    if name in TUNED:
        module = importlib.import_module(f"{__name__}.{name}")
        facts: Backend = module.BACKEND
        return facts
    from .qpsolvers import untuned

    return untuned(name)


def installed_solvers() -> list[str]:
    """The QP backends installed here, by name (asks qpsolvers, imported now)."""
    import qpsolvers

    return sorted(qpsolvers.available_solvers)


def check_solver(solver: str) -> None:
    """Raise :class:`InvalidParameter` unless ``solver`` is a QP backend installed here.

    The default needs no look-up (it is a dependency of qpik), so the default path never
    imports qpsolvers."""
    if solver == DEFAULT:
        return
    installed = installed_solvers()
    if solver not in installed:
        close = difflib.get_close_matches(str(solver), installed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise InvalidParameter(
            f"QP solver {solver!r} is not installed{hint}; installed: {installed}"
        )
