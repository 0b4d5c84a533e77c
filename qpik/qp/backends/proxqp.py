"""proxqp's dense solver, called directly (qpsolvers' ``proxqp.dense.solve`` takes too few of its
settings)."""

from __future__ import annotations

from typing import Any

import numpy as np
from proxsuite import proxqp

from ...exceptions import NoSolutionFound
from ..conditioning import QuadraticProgram
from ..problem import Problem
from ..types import Solution
from .base import Backend, Retry


def qp_proxqp(problem: Problem | QuadraticProgram, **settings: Any) -> Solution:
    """Solve the QP with proxqp's dense solver, as qpsolvers calls it (its backend, defaults and
    rows: the limits' rows, then the bounds as rows) but through a ``proxqp.dense.QP``, whose
    settings include what ``proxqp.dense.solve`` does not take, such as ``eps_primal_inf``
    (its level options). Degrees of freedom without a bound get no row (qpsolvers gives
    them one, from -inf to inf, which constrains nothing).

    ``settings`` override :data:`BACKEND`'s options: ``mu_in``, ``mu_eq`` and ``rho`` go to
    ``init`` (as ``proxqp.dense.solve`` passes them), ``initial_guess`` names a
    ``proxqp.InitialGuess``, the others are ``proxqp.Settings``. A finite answer proxqp does not
    call solved comes back with its status in place of "optimal", for :func:`qpik.qp.driver.qp`
    to verify,
    as from :func:`qpik.qp.backends.qpsolvers.qp_qpsolvers`.
    """
    options = {**BACKEND.options, **settings}
    equality, inequality = problem.equality, problem.inequality
    bounded = np.isfinite(problem.lower) | np.isfinite(problem.upper)
    matrices = [np.eye(problem.lower.size)[bounded]]
    lowers, uppers = [problem.lower[bounded]], [problem.upper[bounded]]
    if inequality is not None:
        matrices.insert(0, inequality.matrix)
        lowers.insert(0, np.full(inequality.vector.size, -np.inf))
        uppers.insert(0, inequality.vector)
    rows = np.concatenate(matrices)
    backend = proxqp.dense.QP(
        problem.lower.size,
        0 if equality is None else equality.vector.size,
        len(rows),
        dense_backend=proxqp.dense.DenseBackend.PrimalDualLDLT,
    )
    steps = {key: options.pop(key) for key in ("rho", "mu_eq", "mu_in") if key in options}
    guess = options.pop("initial_guess", "EQUALITY_CONSTRAINED_INITIAL_GUESS")
    backend.settings.initial_guess = getattr(proxqp.InitialGuess, guess)
    for key, value in options.items():
        setattr(backend.settings, key, value)
    try:
        backend.init(
            problem.hessian,
            problem.linear,
            None if equality is None else equality.matrix,
            None if equality is None else equality.vector,
            rows,
            np.concatenate(lowers),
            np.concatenate(uppers),
            manual_minimal_H_eigenvalue=0.0,  # what proxqp.dense.solve passes
            **steps,
        )
        backend.solve()
    except Exception as error:  # proxsuite's own errors
        raise NoSolutionFound(problem, "proxqp", f"{type(error).__name__}: {error}") from error
    results = backend.results
    x = np.array(results.x, dtype=float)
    if not np.all(np.isfinite(x)):
        raise NoSolutionFound(problem, "proxqp", str(results.info.status))
    solved = results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
    return Solution(
        x,
        "optimal" if solved else str(results.info.status),
        None if equality is None else np.array(results.y, dtype=float),
        None if inequality is None else np.array(results.z[: inequality.vector.size], dtype=float),
    )


BACKEND = Backend(
    qp_proxqp,
    options={"eps_abs": 1e-12, "eps_rel": 0.0, "mu_in": 1e-3, "max_iter": 100},
    level_options={
        "eps_abs": 1e-12,
        "eps_rel": 0.0,
        "mu_in": 1e-8,
        "eps_primal_inf": 1e-14,
        "initial_guess": "NO_INITIAL_GUESS",
    },
    retry=Retry({"mu_in": 1e-1}, 1e-12),
)
"""proxqp's ``mu_in`` is lowered from 0.1 because with it proxqp called feasible no-slip steps (a
base's step at a corner of its speed box) primal infeasible. Its iterations are capped at 100:
on numerically hopeless problems (pose cost 1e20) it spent 85 s on one step, now under a
second; a well-posed step takes it a few tens. Every answer is verified anyway
(:func:`qpik.qp.verification.broken`).

At the levels of a hierarchy it needs three changes, each of which, undone, makes it refuse steps
of ``tasks/quad_panda_feet_first.toml`` or ``tasks/panda_hand_over_elbow.toml``:

* ``eps_primal_inf`` 1e-14 (from 1e-4): proxsuite 0.8's primal infeasibility test counts the
  missing lower side of a row (-inf, kept as -1e20) with the wrong sign, so that a step which
  lowers a multiplier passes for a certificate; with 1e-4 proxqp called levels infeasible
  where ``z = 0`` is feasible. No level is infeasible, and an infeasible answer fails
  verification anyway.
* ``initial_guess`` none (from the minimizer with the equality rows alone, here the unconstrained
  one, far outside the slivers): it starts from ``z = 0``. From that guess it also stopped
  0.022 rad from daqp's step, and verification, whose tests are first-order, accepted it.
* ``mu_in`` 1e-8, its floor: with 1e-3 or 1e-5 it still called levels infeasible.

With them its steps are within 3.2e-7 of daqp's there.

Its retry goes back to its default ``mu_in`` on a regularized Hessian."""
