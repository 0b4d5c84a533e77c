"""clarabel, through qpsolvers, sparse, at tightened gap and KKT tolerances."""

from __future__ import annotations

from .base import Backend, Retry
from .qpsolvers import through_qpsolvers

OPTIONS = {
    "tol_gap_abs": 1e-16,
    "tol_gap_rel": 1e-16,
    "tol_feas": 1e-14,
    "tol_ktratio": 1e-12,
}

BACKEND = Backend(
    through_qpsolvers("clarabel", OPTIONS, sparse=True),
    options=OPTIONS,
    level_options={},
    retry=Retry(
        {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}, 0.0, conditioned=False
    ),
)
"""clarabel's gap and KKT tolerances are tightened below 1e-12: with 1e-12 its steps were up to
5e-6 off daqp's at small costs and damping. At the levels of a hierarchy it runs with the same
tolerances: with 1e-11 it left multipliers on rows that do not bind (4 of the floating base's 300
steps refused, others 4.6e-5 from daqp's).

Its retry, where it stopped short of its tightest tolerances ("AlmostSolved"), runs to looser
ones on the QP as it is (its own equilibration then does better than on the conditioned one)."""
