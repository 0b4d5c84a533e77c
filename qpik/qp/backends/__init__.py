"""QP backends by name: one module per backend with its solve call, options and retry, each
imported when first used (qpsolvers too, which only the backends it drives need).

A new backend is a module here with a ``BACKEND`` and its name in :data:`TUNED`; any other
installed qpsolvers backend runs through :func:`qpik.qp.backends.qpsolvers.untuned` with its
defaults.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

from ...exceptions import InvalidParameter

if TYPE_CHECKING:
    from ..types import Solution

DEFAULT = "daqp"
"""The default backend; a dependency of qpik, so installed wherever qpik is."""

TUNED = ("daqp", "quadprog", "osqp", "clarabel", "proxqp")
"""The backends with a module here (their tolerances, under which every one of them gives the
same step to 1e-6 or better); the tests run each that is installed."""


class Retry(NamedTuple):
    r"""How a backend retries once, after a refusal or an answer that fails verification.

    Attributes:
        settings: Backend settings that replace its :attr:`Backend.options`' for the retry.
        regularization: :math:`\epsilon` added to the conditioned Hessian's diagonal (only
            when ``conditioned``), whose largest entry is 1, :math:`DHD / \sigma + \epsilon I`:
            a relative change of the curvature by :math:`\epsilon`,
            within what double precision resolves when large costs and a small damping
            make :math:`H` numerically singular. The answer is still verified against the
            original QP.
        conditioned: Whether the retry sees the conditioned QP or the QP as it is.
    """

    settings: dict[str, Any]
    regularization: float
    conditioned: bool = True


DEFAULT_RETRY = Retry({}, 1e-12)
"""The retry of a backend that names none: a regularized Hessian (quadprog's Cholesky
factorization refuses a numerically singular one)."""


class Backend(NamedTuple):
    """One QP backend's facts.

    Attributes:
        solve: ``solve(program, **settings) -> Solution``; ``settings`` override ``options``.
            A finite answer the backend does not call solved comes back with its status in
            place of "optimal", for :func:`qpik.qp.driver.qp` to verify.
        options: Its settings for a step.
        level_options: Its settings for the levels of a hierarchy
            (:func:`qpik.qp.hierarchy.strict_qp`), where they differ from ``options`` (they
            override its entries); ``python benchmarks/strict_backends.py`` measures them.
        retry: Its one retry (:func:`qpik.qp.driver.qp`).
        exact: Whether it is an active-set backend, whose answer solves the KKT system of its
            final working set and whose multipliers it checks for sign: its steps are verified
            for feasibility only. The others' are verified for optimality too
            (:data:`qpik.qp.verification.OPTIMALITY_TOLERANCE`).
    """

    solve: Callable[..., Solution]
    options: dict[str, Any]
    level_options: dict[str, Any]
    retry: Retry = DEFAULT_RETRY
    exact: bool = False


def backend(name: str) -> Backend:
    """The backend ``name``, its module imported on first use.

    Raises:
        InvalidParameter: if ``name`` is not installed (:func:`check_solver`).
    """
    check_solver(name)
    if name in TUNED:
        module = importlib.import_module(f"{__name__}.{name}")
        return module.BACKEND  # type: ignore[no-any-return]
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
