"""Helpers the tests share: random configurations, finite differences, the QP backends to test."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import qpsolvers

import qpik

TASKS = Path(__file__).resolve().parents[1] / "tasks"
"""The scenario files (tests run from an empty working directory: see conftest.py)."""
ROBOTS = ("planar_2link", "panda", "ur5e")
SOLVERS = ("daqp", "osqp", "clarabel", "proxqp", "quadprog")


def solver_params() -> list[object]:
    """Each backend qpik tests, skipped with a reason where it is not installed."""
    return [
        pytest.param(
            name,
            marks=pytest.mark.skipif(
                name not in qpsolvers.available_solvers,
                reason=f"QP backend {name} is not installed (pip install the 'dev' extra)",
            ),
        )
        for name in SOLVERS
    ]


def random_q(model: mujoco.MjModel, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
    """A configuration drawn uniformly inside the joint ranges, ``margin`` [rad] from each end."""
    q = model.qpos0.copy()
    for joint in range(model.njnt):
        low, high = model.jnt_range[joint]
        if model.jnt_limited[joint]:
            q[model.jnt_qposadr[joint]] = rng.uniform(low + margin, high - margin)
    return q


def finite_difference(task: qpik.Task, config: qpik.Configuration, v: np.ndarray) -> np.ndarray:
    """Central difference of ``-e`` along ``v``, stepping on the manifold with mj_integratePos."""
    model, q, eps = config.model, config.q, 1e-6
    errors = []
    for sign in (1.0, -1.0):
        moved = q.copy()
        mujoco.mj_integratePos(model, moved, v, sign * eps)
        config.update(moved)
        errors.append(task.error(config))
    config.update(q)
    return -(errors[0] - errors[1]) / (2 * eps)
