"""Shared helpers: random configurations, finite differences, the QP backends to run tests with."""

from __future__ import annotations

import ctypes.util
import os
import sys
from pathlib import Path

if "MUJOCO_GL" not in os.environ and ctypes.util.find_library("EGL"):
    # Offscreen rendering (tests/test_render.py) without a display; read when mujoco is imported.
    os.environ["MUJOCO_GL"] = "egl"

import mujoco
import numpy as np
import pytest
import qpsolvers
from hypothesis import settings

import qpik

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))  # soak, reliability

# The suite is deterministic: hypothesis draws the same examples on every run and machine.
settings.register_profile("deterministic", derandomize=True, database=None)
settings.load_profile("deterministic")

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


@pytest.fixture(params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture
def panda() -> mujoco.MjModel:
    return qpik.load_robot("panda")


@pytest.fixture
def ur5e() -> mujoco.MjModel:
    return qpik.load_robot("ur5e")
