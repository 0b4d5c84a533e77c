"""quadprog, through qpsolvers, with its defaults."""

from __future__ import annotations

from .base import Backend
from .qpsolvers import through_qpsolvers

BACKEND = Backend(through_qpsolvers("quadprog"), options={}, level_options={})
"""quadprog retries on a regularized Hessian (:data:`qpik.qp.backends.DEFAULT_RETRY`): its
Cholesky factorization refuses a numerically singular one."""
