"""What qpik knows of a QP backend: its solve call, options, retry, and how it is verified."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from ..types import Solution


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
