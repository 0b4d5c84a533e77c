"""Limits hold after every integration, on every robot and backend; the QP stays feasible."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import ROBOTS, random_q, solver_params

import qpik

FAR_TARGETS = {
    "planar_2link": [(6.0, 1.0, 0.0), (-1.0, -3.9, 0.0), (0.1, 0.2, 0.0)],
    "panda": [(1.5, 0.5, 0.3), (-0.2, -0.3, 1.4), (0.0, 0.0, -0.5)],
    "ur5e": [(1.5, 0.0, 0.2), (0.1, 0.1, 1.6), (-0.3, 0.6, -0.4)],
}


def run_and_check(
    model: mujoco.MjModel,
    config: qpik.Configuration,
    tasks: list[qpik.Task],
    solver: str,
    steps: int,
    dt: float = 0.01,
) -> None:
    position = qpik.JointPositionLimit(model)
    velocity = qpik.JointVelocityLimit(model)
    ranges = model.jnt_range[position.joints]
    qpos = model.jnt_qposadr[position.joints]
    v_max = velocity.max_velocity
    dofs = model.jnt_dofadr[velocity.joints]
    for _ in range(steps):
        result = qpik.step(config, tasks, dt, limits=[position, velocity], solver=solver)
        assert np.all(np.isfinite(result.dq))
        assert np.all(np.abs(result.dq[dofs]) <= v_max * dt + 1e-9)
        config.integrate(result.dq)
        q = config.q[qpos]
        assert np.all(q >= ranges[:, 0] - 1e-9) and np.all(q <= ranges[:, 1] + 1e-9)


@pytest.mark.parametrize("solver", solver_params())
@pytest.mark.parametrize("name", ROBOTS)
def test_limits_hold_on_long_runs_toward_far_targets(name: str, solver: str) -> None:
    model = qpik.load_robot(name)
    config = qpik.Configuration(model)
    task = qpik.PoseTask("ee", orientation_cost=0.0 if name == "planar_2link" else 0.5)
    posture = qpik.PostureTask(model, cost=1e-3)
    for target in FAR_TARGETS[name]:
        pose = np.eye(4)
        pose[:3, 3] = target
        task.set_target(pose)
        run_and_check(model, config, [task, posture], solver, steps=150)


def test_limits_hold_while_a_posture_pulls_every_joint_past_its_range(robot: str) -> None:
    model = qpik.load_robot(robot)
    posture = qpik.PostureTask(model, cost=1.0)
    posture.set_target(model.jnt_range[:, 1] + 1.0)
    run_and_check(model, qpik.Configuration(model), [posture], "daqp", steps=400, dt=0.02)


@pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # starts outside on purpose
def test_out_of_range_start_moves_back_in_monotonically(panda: mujoco.MjModel) -> None:
    q = panda.key("home").qpos.copy()
    q[1] = 1.7628 + 0.3  # joint2 0.3 rad above its range
    q[3] = -3.0718 - 0.2  # joint4 0.2 rad below
    config = qpik.Configuration(panda, q)
    posture = qpik.PostureTask(panda, cost=1.0)
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda, 0.5)]
    outside = [limits[0].range_violation(config.q)]
    for _ in range(120):
        result = qpik.step(config, [posture], dt=0.01, limits=limits)
        assert result.dq[1] <= 0.0 and result.dq[3] >= 0.0
        config.integrate(result.dq)
        outside.append(limits[0].range_violation(config.q))
    assert np.all(np.diff(outside) <= 0.0)
    assert outside[0] == pytest.approx(0.3) and outside[-1] == 0.0


@pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # starts outside on purpose
def test_out_of_range_start_with_a_far_task_stays_feasible(panda: mujoco.MjModel) -> None:
    q = panda.key("home").qpos.copy()
    q[5] = -0.5  # joint6 below its lower end of -0.0175
    config = qpik.Configuration(panda, q)
    task = qpik.PoseTask("ee")
    task.set_target(np.diag([1.0, -1.0, -1.0, 1.0]) + np.array([[0, 0, 0, 0.6]] * 3 + [[0] * 4]))
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda, 0.0)]
    result = qpik.step(config, [task], dt=0.01, limits=limits)
    np.testing.assert_array_equal(result.dq, 0.0)  # zero speed limits leave only dq = 0


def test_velocity_limits_from_scalar_mapping_and_model(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    everywhere = qpik.JointVelocityLimit(panda, 1.5).bounds(config, 0.1)
    np.testing.assert_allclose(everywhere.upper, 0.15)
    np.testing.assert_array_equal(np.arange(7)[everywhere.dofs], np.arange(7))
    some = qpik.JointVelocityLimit(panda, {"joint2": 1.0, "joint7": 2.0}).bounds(config, 0.1)
    np.testing.assert_array_equal(np.arange(7)[some.dofs], [1, 6])
    np.testing.assert_allclose(some.lower, [-0.1, -0.2])
    published = qpik.JointVelocityLimit(panda).max_velocity
    np.testing.assert_allclose(published, [2.175] * 4 + [2.61] * 3)


def test_velocity_limit_errors(panda: mujoco.MjModel) -> None:
    bare = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='hinge'/><geom size='.1'/></body>"
        "</worldbody></mujoco>"
    )
    with pytest.raises(qpik.MissingLimits, match="pass max_velocity"):
        qpik.JointVelocityLimit(bare)
    with pytest.raises(qpik.InvalidJoint, match="'joint1'"):
        qpik.JointVelocityLimit(panda, {"elbow": 1.0})
    with pytest.raises(qpik.InvalidParameter, match=">= 0"):
        qpik.JointVelocityLimit(panda, -1.0)
    with pytest.raises(qpik.InvalidParameter, match="mapping"):
        qpik.JointVelocityLimit(panda, [1.0, 2.0])  # type: ignore[arg-type]
    with pytest.raises(qpik.InvalidParameter, match=r"\(0, 1\]"):
        qpik.JointPositionLimit(panda, gain=2.0)


def test_position_limit_gain_scales_the_distance_to_the_bound(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(7)
    config = qpik.Configuration(panda, random_q(panda, rng))
    full = qpik.JointPositionLimit(panda).bounds(config, 0.01)
    lower, upper = full.lower.copy(), full.upper.copy()
    half = qpik.JointPositionLimit(panda, gain=0.5).bounds(config, 0.01)
    np.testing.assert_allclose(half.lower, 0.5 * lower)
    np.testing.assert_allclose(half.upper, 0.5 * upper)
    np.testing.assert_allclose(lower, panda.jnt_range[:, 0] - config.q)
