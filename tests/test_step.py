"""step(): the QP is closed-form DLS when no limit binds; the baselines; backends agree."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import random_q, solver_params

import qpik


def reach(model: mujoco.MjModel, rng: np.random.Generator, **costs: object) -> qpik.PoseTask:
    """A pose task on "ee" toward the pose of a random configuration."""
    config = qpik.Configuration(model, random_q(model, rng))
    task = qpik.PoseTask("ee", "site", **costs)  # type: ignore[arg-type]
    task.set_target(config.frame_pose("ee", "site"))
    return task


def dls_formula(jacobian: np.ndarray, error: np.ndarray, damping: float) -> np.ndarray:
    """The seeds' closed form J^T (J J^T + lambda^2 I)^-1 e."""
    gram = jacobian @ jacobian.T + damping**2 * np.eye(len(error))
    return jacobian.T @ np.linalg.solve(gram, error)


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.mark.parametrize("name", ["panda", "ur5e"])
def test_qp_step_is_closed_form_dls_when_no_limit_binds(name: str) -> None:
    model = qpik.load_robot(name)
    rng = np.random.default_rng(3)
    limits = [qpik.JointPositionLimit(model)]
    unbound = 0
    for _ in range(25):
        q = random_q(model, rng, margin=0.3)
        config = qpik.Configuration(model, q + rng.uniform(-0.1, 0.1, size=model.nq))
        task = qpik.PoseTask("ee")
        task.set_target_from_configuration(config)
        config.update(q)
        expected = dls_formula(task.jacobian(config), task.error(config), 0.05)
        for method in ("qp", "dls"):
            result = qpik.step(config, [task], dt=0.01, damping=0.05, method=method)
            assert relative(result.dq, expected) <= 1e-9
        limited = qpik.step(config, [task], dt=0.01, limits=limits, damping=0.05)
        if not limited.active:
            assert relative(limited.dq, expected) <= 1e-9
            unbound += 1
    assert unbound >= 10, "enough limited steps must be free of binding limits"


def test_weighted_qp_step_is_weighted_dls(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        costs = rng.uniform(0.1, 3.0, size=6)
        task = reach(panda, rng, position_cost=costs[:3], orientation_cost=costs[3:], gain=0.7)
        posture = qpik.PostureTask(panda, cost=rng.uniform(0.01, 0.1, size=7), gain=0.5)
        config = qpik.Configuration(panda, random_q(panda, rng))
        damping = 0.03
        w1, w2 = np.diag(task.cost), np.diag(posture.cost)
        j1, e1 = task.jacobian(config), task.error(config)
        j2, e2 = posture.jacobian(config), posture.error(config)
        hessian = j1.T @ w1 @ w1 @ j1 + j2.T @ w2 @ w2 @ j2 + damping**2 * np.eye(7)
        gradient = j1.T @ w1 @ w1 @ (0.7 * e1) + j2.T @ w2 @ w2 @ (0.5 * e2)
        expected = np.linalg.solve(hessian, gradient)
        for method in ("qp", "dls"):
            result = qpik.step(config, [task, posture], dt=0.01, damping=damping, method=method)
            assert relative(result.dq, expected) <= 1e-9


def test_pinv_is_the_zero_damping_limit_on_full_rank_jacobians(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        task = reach(panda, rng)
        config = qpik.Configuration(panda, random_q(panda, rng))
        jacobian = task.jacobian(config)
        assert np.linalg.svd(jacobian, compute_uv=False)[-1] > 1e-3
        pinv = qpik.step(config, [task], dt=0.01, method="pinv").dq
        np.testing.assert_allclose(pinv, np.linalg.pinv(jacobian) @ task.error(config), atol=1e-10)
        gaps = [
            relative(qpik.step(config, [task], dt=0.01, damping=damping).dq, pinv)
            for damping in (1e-1, 1e-2, 1e-3, 1e-4)
        ]
        assert np.all(np.diff(gaps) < 0.0)
        assert gaps[-1] < 1e-2
        assert gaps[-1] < 0.02 * gaps[-2], "the gap shrinks as lambda^2"


def test_transpose_step_is_gamma_jt_e(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(6)
    task = reach(panda, rng)
    config = qpik.Configuration(panda)
    jacobian, error = task.jacobian(config), task.error(config)
    fixed = qpik.step(config, [task], dt=0.01, method="transpose", gamma=0.3)
    np.testing.assert_allclose(fixed.dq, 0.3 * jacobian.T @ error, atol=1e-12)
    best = qpik.step(config, [task], dt=0.01, method="transpose").dq
    image = jacobian @ jacobian.T @ error
    np.testing.assert_allclose(best, (error @ image) / (image @ image) * jacobian.T @ error)


@pytest.mark.parametrize("method", ["qp", "dls", "pinv", "transpose"])
def test_satisfied_task_gives_zero_step(panda: mujoco.MjModel, method: str) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    task.set_target_from_configuration(config)
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda)]
    result = qpik.step(config, [task], dt=0.01, limits=limits, method=method)  # type: ignore[arg-type]
    np.testing.assert_allclose(result.dq, 0.0, atol=1e-12)
    assert result.limits_ignored == (method != "qp")


@pytest.mark.parametrize("method", ["qp", "dls", "pinv"])
def test_error_falls_monotonically_on_a_reachable_target(method: str) -> None:
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    task = qpik.PoseTask("ee", gain=0.5)
    target = config.frame_pose("ee", "site")
    target[:3, 3] += [0.15, 0.1, -0.1]
    task.set_target(target)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    errors = []
    for _ in range(60):
        result = qpik.step(config, [task], dt=0.01, limits=limits, method=method)  # type: ignore[arg-type]
        errors.append(np.linalg.norm(result.task_errors[0]))
        config.integrate(result.dq)
    above_roundoff = np.array(errors)[np.array(errors) > 1e-10]
    assert np.all(np.diff(above_roundoff) < 0.0)
    assert errors[-1] < 1e-6


def test_result_carries_diagnostics(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    target = config.frame_pose("ee", "site")
    target[:3, 3] += [0.3, 0.0, 0.0]
    task.set_target(target)
    result = qpik.step(config, [task], dt=0.01, limits=[qpik.JointVelocityLimit(panda)])
    assert result.method == "qp" and result.solver == "daqp" and result.status == "optimal"
    np.testing.assert_allclose(result.velocity, result.dq / 0.01)
    np.testing.assert_allclose(result.task_errors[0][:3], [0.3, 0.0, 0.0], atol=1e-12)
    assert result.active, "a 30 cm reach in one 10 ms step must hit speed limits"
    joint_of = {panda.joint(j).name: panda.jnt_dofadr[j] for j in range(panda.njnt)}
    for active in result.active:
        assert active.limit == "JointVelocityLimit"
        assert result.dq[joint_of[active.label]] == pytest.approx(active.bound, abs=1e-9)
        assert abs(active.bound) == pytest.approx(0.01 * 2.175, rel=0.21)
    dls = qpik.step(config, [task], dt=0.01, limits=[qpik.JointVelocityLimit(panda)], method="dls")
    assert dls.solver is None and dls.active == () and dls.limits_ignored


def test_active_joint_position_limit_is_named(panda: mujoco.MjModel) -> None:
    q = panda.key("home").qpos.copy()
    q[3] = -0.0698  # joint4 at its upper end
    config = qpik.Configuration(panda, q)
    posture = qpik.PostureTask(panda, cost=1.0)
    posture.set_target(np.where(np.arange(7) == 3, 0.5, q))  # asks joint4 to go past its range
    result = qpik.step(config, [posture], dt=0.01, limits=[qpik.JointPositionLimit(panda)])
    assert ("joint4", "upper", "JointPositionLimit") in [a[:3] for a in result.active]
    assert result.dq[3] == pytest.approx(0.0, abs=1e-12)


def binding_problem(model: mujoco.MjModel, seed: int) -> tuple[qpik.Configuration, list[qpik.Task]]:
    rng = np.random.default_rng(seed)
    task = reach(model, rng)
    posture = qpik.PostureTask(model, cost=0.05)
    return qpik.Configuration(model, random_q(model, rng, margin=0.05)), [task, posture]


@pytest.mark.parametrize("solver", solver_params())
def test_every_backend_gives_the_same_step(panda: mujoco.MjModel, solver: str) -> None:
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda)]
    bound = 0
    for seed in range(10):
        config, tasks = binding_problem(panda, seed)
        for given in ((), limits):
            reference = qpik.step(config, tasks, dt=0.01, limits=given, solver="daqp")
            result = qpik.step(config, tasks, dt=0.01, limits=given, solver=solver)
            np.testing.assert_allclose(result.dq, reference.dq, atol=1e-6)
            bound += bool(reference.active)
    assert bound >= 5, "the limited problems must actually bind"
