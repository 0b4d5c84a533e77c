"""The unconstrained optimum x = −H⁻¹c, taken without daqp where it is daqp's answer (Python's
qpik.qp.backends.daqp.unconstrained_optimum and the core's Plan::unconstrained_optimum)."""

from __future__ import annotations

import daqp
import mujoco
import numpy as np
import pytest
from test_compiled import assert_same_step

import qpik
from qpik.limits.limit import Equality, Inequality
from qpik.qp.backends.daqp import qp_daqp, unconstrained_optimum
from qpik.qp.conditioning import QuadraticProgram


def program(rng: np.random.Generator, n: int = 6, rows: int = 0) -> QuadraticProgram:
    """A random strictly convex QP whose optimum lies 1 inside its bounds and rows M x <= v."""
    jacobian = rng.normal(size=(n + 2, n))
    hessian = jacobian.T @ jacobian + 1e-3 * np.eye(n)
    linear = rng.normal(size=n)
    optimum = np.linalg.solve(hessian, -linear)
    matrix = rng.normal(size=(rows, n))
    inequality = Inequality(matrix, matrix @ optimum + 1.0) if rows else None
    return QuadraticProgram(hessian, linear, optimum - 1.0, optimum + 1.0, None, inequality)


def daqp_answer(qp: QuadraticProgram) -> tuple[np.ndarray, np.ndarray, int]:
    n = qp.lower.size
    rows = qp.inequality
    matrix = np.zeros((0, n)) if rows is None else rows.matrix
    upper = qp.upper if rows is None else np.concatenate([qp.upper, rows.vector])
    lower = (
        qp.lower if rows is None else np.concatenate([qp.lower, np.full(len(rows.vector), -np.inf)])
    )
    sense = np.zeros(upper.size, dtype=np.intc)
    x, _, exitflag, info = daqp.solve(
        qp.hessian, qp.linear, matrix, upper, lower, sense, primal_tol=1e-12
    )
    return x, info["lam"], exitflag


def assert_daqps(qp: QuadraticProgram, x: np.ndarray) -> None:
    """x is daqp's answer to κ(H) ε of it, and daqp's multipliers are all zero."""
    theirs, multipliers, exitflag = daqp_answer(qp)
    assert exitflag == 1
    np.testing.assert_array_equal(multipliers, 0.0)
    tolerance = 10 * np.linalg.cond(qp.hessian) * np.finfo(float).eps * max(1.0, np.abs(x).max())
    np.testing.assert_allclose(x, theirs, rtol=0, atol=tolerance)


@pytest.mark.parametrize("rows", [0, 4])
def test_an_optimum_inside_every_bound_and_row_is_daqps(rows: int) -> None:
    rng = np.random.default_rng(rows)
    for _ in range(20):
        qp = program(rng, rows=rows)
        x = unconstrained_optimum(qp)
        assert x is not None
        assert_daqps(qp, x)
        fast = qp_daqp(qp)
        np.testing.assert_array_equal(fast.dq, x)
        assert fast.status == "optimal"
        if rows:
            np.testing.assert_array_equal(fast.inequality_multipliers, 0.0)


def test_an_optimum_on_or_beyond_a_bound_or_row_is_left_to_daqp() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        qp = program(rng, rows=2)
        x = unconstrained_optimum(qp)
        assert x is not None
        j = int(rng.integers(x.size))
        upper = qp.upper.copy()
        upper[j] = x[j]  # exactly at the optimum: daqp decides
        assert unconstrained_optimum(qp._replace(upper=upper)) is None
        upper[j] = x[j] - 0.1  # beyond it: the bound binds
        bound = qp._replace(upper=upper)
        assert unconstrained_optimum(bound) is None
        theirs, multipliers, _ = daqp_answer(bound)
        np.testing.assert_array_equal(qp_daqp(bound).dq, theirs)
        assert multipliers[j] > 0.0
        assert qp.inequality is not None
        vector = qp.inequality.vector.copy()
        vector[0] = (qp.inequality.matrix @ x)[0]  # a row met with equality
        assert (
            unconstrained_optimum(qp._replace(inequality=Inequality(qp.inequality.matrix, vector)))
            is None
        )


def test_daqps_own_paths_are_left_to_it() -> None:
    rng = np.random.default_rng(3)
    qp = program(rng)
    diagonal = qp._replace(hessian=np.diag(np.diag(qp.hessian)))  # daqp's diagonal path
    assert unconstrained_optimum(diagonal) is None
    singular = qp.hessian.copy()
    singular[0, :] = singular[:, 0] = 0.0  # a zero row: daqp regularizes it
    assert unconstrained_optimum(qp._replace(hessian=singular)) is None
    spread = qp.hessian.copy()
    spread[1:, 1:] *= 1e-12  # pivots 1e12 apart: daqp regularizes or inverts
    assert unconstrained_optimum(qp._replace(hessian=spread)) is None
    row = rng.normal(size=(1, 6))
    held = row @ (qp.lower + 1.0)  # met at the unconstrained optimum: daqp still solves it
    equality = qp._replace(equality=Equality(row, held))
    theirs = daqp.solve(
        qp.hessian,
        qp.linear,
        row,
        np.concatenate([qp.upper, held]),
        np.concatenate([qp.lower, held]),
        np.array([0] * 6 + [5], dtype=np.intc),
        primal_tol=1e-12,
    )[0]
    np.testing.assert_array_equal(qp_daqp(equality).dq, theirs)


@pytest.mark.parametrize("robot", ["panda", "humanoid"])
def test_the_core_takes_the_same_steps_inside_and_against_the_bounds(robot: str) -> None:
    model = qpik.load_robot(robot)
    config = qpik.Configuration(model)
    frame = "right_hand" if robot == "humanoid" else "ee"
    task = qpik.PoseTask(frame, "site")
    pose = config.frame_pose(frame, "site")
    pose[:3, 3] += [0.05, -0.03, 0.04]
    task.set_target(pose)
    tasks: list[qpik.Task] = [task, qpik.PostureTask(model, 1e-2)]
    inside = assert_same_step(
        config, tasks, [qpik.JointVelocityLimit(model, 100.0)], conditioned=True
    )
    assert not inside.active
    against = assert_same_step(
        config, tasks, [qpik.JointVelocityLimit(model, 0.5)], conditioned=True
    )
    assert against.active


@pytest.mark.parametrize("n", [7, 37])
def test_mujocos_cholesky_reads_the_lower_triangle_alone(n: int) -> None:
    """The core fills and copies H's lower triangle alone (Plan::unconstrained_optimum): MuJoCo's
    factor and solve must not read the upper one, here NaN."""
    rng = np.random.default_rng(n)
    jacobian = rng.normal(size=(n + 2, n))
    hessian = jacobian.T @ jacobian + 1e-3 * np.eye(n)
    linear = rng.normal(size=n)
    full, lower = hessian.copy(), np.tril(hessian) + np.triu(np.full((n, n), np.nan), 1)
    assert mujoco.mju_cholFactor(full, 2e-11) == mujoco.mju_cholFactor(lower, 2e-11) == n
    np.testing.assert_array_equal(np.tril(lower), np.tril(full))
    x, y = np.zeros(n), np.zeros(n)
    mujoco.mju_cholSolve(x, full, linear)
    lower[np.triu_indices(n, 1)] = np.nan  # whatever the factorisation left there
    mujoco.mju_cholSolve(y, lower, linear)
    np.testing.assert_array_equal(y, x)
