"""osqp, through qpsolvers, sparse, at tight tolerances and polished."""

from __future__ import annotations

from .base import Backend
from .qpsolvers import through_qpsolvers

OPTIONS = {"eps_abs": 1e-12, "eps_rel": 1e-12, "polish": True, "max_iter": 100_000}

BACKEND = Backend(
    through_qpsolvers("osqp", OPTIONS, sparse=True),
    options=OPTIONS,
    level_options={},
)
"""osqp is not a backend for strict priorities: at its tolerances it reaches its iteration limit
on levels pinned to slivers, and no other setting tried (looser tolerances, a fixed ``rho``)
solves them."""
