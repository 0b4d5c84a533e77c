"""Floating bases and ball joints: the posture's exact Jacobian, free joints left alone, ball
joint ranges and the safety margin of JointPositionLimit."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from helpers import finite_difference

import qpik
from qpik.limits.joint_position import BALL_SLIDE

FLOATING = """
<mujoco>
  <worldbody>
    <body name="torso" pos="0 0 1">
      <freejoint name="root"/>
      <geom size="0.1"/>
      <body name="upper" pos="0 0 -0.3">
        <joint name="hip" type="ball" range="0 30"/>
        <geom size="0.05"/>
        <body name="lower" pos="0 0 -0.3">
          <joint name="knee" axis="0 1 0" range="-100 0"/>
          <geom size="0.05"/>
          <site name="foot" pos="0 0 -0.3"/>
        </body>
      </body>
      <body name="arm" pos="0.2 0 0">
        <joint name="shoulder" type="ball"/>
        <geom size="0.05"/>
        <site name="hand" pos="0.3 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture
def floating() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(FLOATING)


def random_rotation(rng: np.random.Generator, angle: float) -> np.ndarray:
    """A unit quaternion of ``angle`` [rad] about a random axis."""
    axis = rng.normal(size=3)
    quaternion = np.empty(4)
    mujoco.mju_axisAngle2Quat(quaternion, axis / np.linalg.norm(axis), angle)
    return quaternion


def random_floating_q(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    q = model.qpos0.copy()
    q[0:3] = rng.normal(size=3)
    q[3:7] = random_rotation(rng, rng.uniform(0.1, 3.0))
    q[7:11] = random_rotation(rng, rng.uniform(0.1, 3.0))
    q[11] = rng.uniform(-1.7, 0.0)
    q[12:16] = random_rotation(rng, rng.uniform(0.1, 3.0))
    return q


@pytest.mark.parametrize("free_joints", [False, True])
def test_posture_jacobian_matches_finite_differences_on_free_and_ball_joints(
    floating: mujoco.MjModel, free_joints: bool
) -> None:
    rng = np.random.default_rng(3)
    task = qpik.PostureTask(floating, cost=1.0, free_joints=free_joints)
    for _ in range(10):
        task.set_target(random_floating_q(floating, rng))
        config = qpik.Configuration(floating, random_floating_q(floating, rng))
        jacobian = task.jacobian(config)
        for _ in range(3):
            v = rng.normal(size=floating.nv)
            np.testing.assert_allclose(
                jacobian @ v, finite_difference(task, config, v), atol=1e-6, rtol=1e-6
            )


def test_posture_rotation_blocks_are_the_inverse_left_jacobian(floating: mujoco.MjModel) -> None:
    """The docstring's formula: J_l^{-1}(phi) = J_r^{-1}(phi)^T = I - [phi]x / 2 + ..."""
    rng = np.random.default_rng(4)
    task = qpik.PostureTask(floating)
    task.set_target(random_floating_q(floating, rng))
    config = qpik.Configuration(floating, random_floating_q(floating, rng))
    error, jacobian = task.error(config), task.jacobian(config)
    for dof in (3, 6, 10):
        phi = error[dof : dof + 3]
        theta = np.linalg.norm(phi)
        skew = qpik.se3.skew(phi)
        coefficient = 1 / theta**2 - 1 / (2 * theta * math.tan(theta / 2))
        expected = np.eye(3) - skew / 2 + coefficient * skew @ skew
        np.testing.assert_allclose(jacobian[dof : dof + 3, dof : dof + 3], expected, atol=1e-12)
    np.testing.assert_array_equal(jacobian[0:3, 0:3], np.eye(3))  # free translation, world frame


def test_posture_leaves_free_joints_alone_unless_asked(floating: mujoco.MjModel) -> None:
    default = qpik.PostureTask(floating, cost=2.0)
    np.testing.assert_array_equal(default.cost[:6], 0.0)
    np.testing.assert_array_equal(default.cost[6:], 2.0)
    included = qpik.PostureTask(floating, cost=2.0, free_joints=True)
    np.testing.assert_array_equal(included.cost, 2.0)
    with pytest.raises(qpik.InvalidParameter, match=r"weighs free joint 'root'.*free_joints=True"):
        qpik.PostureTask(floating, cost=np.ones(floating.nv))
    explicit = qpik.PostureTask(floating, cost=np.r_[np.zeros(6), np.ones(floating.nv - 6)])
    np.testing.assert_array_equal(explicit.cost[:6], 0.0)
    config = qpik.Configuration(floating)
    q = config.q
    q[0:3] += [1.0, 0.0, 0.0]
    config.update(q)
    assert default.residual(config).jacobian.shape == (floating.nv - 6, floating.nv)
    result = qpik.step(config, [default], dt=0.01, damping=1e-3)
    np.testing.assert_array_equal(result.dq, 0.0)  # only the base is off its target
    result = qpik.step(config, [included], dt=0.01, damping=1e-3)
    assert result.dq[0] < -0.9


def test_a_standing_robot_is_not_dragged_back_by_its_posture() -> None:
    """quad_panda 1 m away from its home with yaw 0.5: posture and a hand task held in place
    leave the base where it stands (before: dragged to 0.705 m, yaw 0.078)."""
    model = qpik.load_robot("quad_panda")
    config = qpik.Configuration(model)
    q = config.q
    q[0] += 1.0
    mujoco.mju_axisAngle2Quat(q[3:7], np.array([0.0, 0.0, 1.0]), 0.5)
    q[7 + 1] += 0.3  # an arm joint off its home, for the posture to pull back
    config.update(q)
    hand = qpik.PoseTask("arm2_ee", "site")
    hand.set_target_from_configuration(config)
    posture = qpik.PostureTask(model, cost=1e-1)
    for _ in range(100):
        result = qpik.step(config, [hand, posture], dt=0.01, damping=1e-3)
        config.integrate(result.dq)
    base = config.q
    assert base[0] == pytest.approx(1.0, abs=1e-6)
    yaw = 2 * math.atan2(base[6], base[3])
    assert yaw == pytest.approx(0.5, abs=1e-6)
    assert abs(base[8] - model.key_qpos[0][8]) < 1e-3  # the arm joint did come home


def ball_angle(q: np.ndarray, address: int) -> float:
    phi = np.empty(3)
    mujoco.mju_quat2Vel(phi, q[address : address + 4] / np.linalg.norm(q[address : address + 4]), 1)
    return float(np.linalg.norm(phi))


def test_ball_joint_range_holds_against_a_posture_beyond_it(floating: mujoco.MjModel) -> None:
    """A 30 degree ball range, a posture at 90 degrees: before, 90 degrees was reached and
    violation() said 0."""
    config = qpik.Configuration(floating)
    target = config.q
    mujoco.mju_axisAngle2Quat(target[7:11], np.array([1.0, 1.0, 0.0]) / math.sqrt(2), math.pi / 2)
    posture = qpik.PostureTask(floating, cost=1.0)
    posture.set_target(target)
    limit = qpik.JointPositionLimit(floating)
    largest = math.radians(30)
    for _ in range(50):
        result = qpik.step(config, [posture], dt=0.01, limits=[limit], damping=1e-3)
        assert limit.violation(config.q, result.dq, 0.01)["range viol [rad]"] <= 1e-9
        config.integrate(result.dq)
    band = 3 * BALL_SLIDE**2 * (largest / 2 / math.sin(largest / 2)) ** 2 * largest
    assert largest - band - 1e-9 <= ball_angle(config.q, 7) <= largest
    assert limit.range_violation(target) == pytest.approx(math.pi / 2 - largest)
    free_step = qpik.step(config, [posture], dt=0.01, damping=1e-3).dq
    assert limit.violation(config.q, free_step, 0.01)["range viol [rad]"] > 0.5


@pytest.mark.parametrize(
    ("start", "axis", "angle"),
    [(30, (0, 1, 0), 60), (10, (0, 1, 0), 60), (0, (1, 1, 0), 90), (29, (0, 1, 1), 170)],
)
def test_ball_joint_slides_along_its_limit_without_passing_it(
    floating: mujoco.MjModel, start: float, axis: tuple[float, ...], angle: float
) -> None:
    config = qpik.Configuration(floating)
    q = config.q
    mujoco.mju_axisAngle2Quat(q[7:11], np.array([1.0, 0.0, 0.0]), math.radians(start))
    config.update(q)
    target = config.q
    direction = np.array(axis, dtype=float) / np.linalg.norm(axis)
    mujoco.mju_axisAngle2Quat(target[7:11], direction, math.radians(angle))
    posture = qpik.PostureTask(floating, cost=1.0)
    posture.set_target(target)
    limit = qpik.JointPositionLimit(floating)
    for _ in range(100):
        config.integrate(qpik.step(config, [posture], dt=0.01, limits=[limit]).dq)
        assert limit.range_violation(config.q) <= 1e-9
    phi = np.empty(3)
    mujoco.mju_quat2Vel(phi, config.q[7:11], 1)
    assert np.linalg.norm(phi) == pytest.approx(math.radians(30), abs=1e-3)
    assert phi @ direction / np.linalg.norm(phi) > math.cos(math.radians(0.5))  # slid over


def test_ball_angle_rows_match_finite_differences(floating: mujoco.MjModel) -> None:
    """Near the limit the rows' mean is the angle's gradient; their tilt is the docstring's."""
    rng = np.random.default_rng(5)
    limit = qpik.JointPositionLimit(floating)
    largest = math.radians(30)
    rho = (largest / 2 / math.sin(largest / 2)) ** 2
    band = 3 * BALL_SLIDE**2 * rho * largest
    tilt = math.sqrt(3) * BALL_SLIDE * rho / (1 - math.sqrt(3) * BALL_SLIDE)
    for depth in (-0.01, 0.0, 0.5 * band, 2 * band, 0.01):
        q = random_floating_q(floating, rng)
        q[7:11] = random_rotation(rng, largest - depth)
        config = qpik.Configuration(floating, q)
        rows = limit.inequality(config, 0.01)
        assert rows is not None and set(rows.labels) == {"hip"}
        v, eps = rng.normal(size=floating.nv), 1e-6
        angles = []
        for sign in (1.0, -1.0):
            moved = q.copy()
            mujoco.mj_integratePos(floating, moved, v, sign * eps)
            angles.append(ball_angle(moved, 7))
        derivative = (angles[0] - angles[1]) / (2 * eps)
        assert rows.matrix.mean(axis=0) @ v == pytest.approx(derivative, abs=1e-6)
        np.testing.assert_allclose(rows.vector, max(0.0, depth - band), atol=1e-12)
        expected_tilt = tilt * min(1.0, max(0.0, (band - depth) / band))
        if expected_tilt > 0:
            axis = rows.matrix.mean(axis=0)[6:9]
            sideways = rows.matrix[:, 6:9] - axis
            np.testing.assert_allclose(np.linalg.norm(sideways, axis=1), expected_tilt)
            np.testing.assert_allclose(sideways @ axis, 0.0, atol=1e-12)
        else:
            assert len(rows.vector) == 1
    q[7:11] = random_rotation(rng, 0.5 * largest)  # far from the limit: the box holds it
    assert limit.inequality(qpik.Configuration(floating, q), 0.01) is None


def test_ball_joint_at_rest_has_only_its_box(floating: mujoco.MjModel) -> None:
    config = qpik.Configuration(floating)
    limit = qpik.JointPositionLimit(floating)
    assert limit.inequality(config, 0.01) is None
    box = limit.bounds(config, 0.01)
    np.testing.assert_allclose(box.upper[-3:], math.radians(30) / math.sqrt(3))
    # a full step against the box cannot pass the range (triangle inequality on SO(3))
    q = config.q
    mujoco.mj_integratePos(floating, q, np.r_[np.zeros(6), box.upper[-3:], 0, 0, 0, 0], 1.0)
    assert ball_angle(q, 7) <= math.radians(30) + 1e-12


def test_margin_shrinks_every_range(floating: mujoco.MjModel, panda: mujoco.MjModel) -> None:
    limit = qpik.JointPositionLimit(panda, margin=0.1)
    config = qpik.Configuration(panda)
    box = limit.bounds(config, 0.01)
    np.testing.assert_allclose(box.upper, panda.jnt_range[:, 1] - 0.1 - config.q)
    np.testing.assert_allclose(box.lower, panda.jnt_range[:, 0] + 0.1 - config.q)
    ball = qpik.JointPositionLimit(floating, margin=0.1)
    config = qpik.Configuration(floating)
    target = config.q
    mujoco.mju_axisAngle2Quat(target[7:11], np.array([0.0, 1.0, 0.0]), 1.0)
    target[11] = -2.0  # past the knee's -100 degrees
    posture = qpik.PostureTask(floating, cost=1.0)
    posture.set_target(target)
    for _ in range(50):
        config.integrate(qpik.step(config, [posture], dt=0.01, limits=[ball]).dq)
    assert ball_angle(config.q, 7) == pytest.approx(math.radians(30) - 0.1, abs=1e-3)
    assert ball_angle(config.q, 7) <= math.radians(30) - 0.1
    assert config.q[11] == pytest.approx(math.radians(-100) + 0.1, abs=1e-9)


def test_a_start_inside_the_margin_stays_feasible_and_moves_back_out(
    panda: mujoco.MjModel,
) -> None:
    q = qpik.Configuration(panda).q
    q[0] = panda.jnt_range[0, 1] - 0.01  # inside a 0.1 margin
    config = qpik.Configuration(panda, q)
    limit = qpik.JointPositionLimit(panda, margin=0.1)
    box = limit.bounds(config, 0.01)
    assert box.upper[0] == 0.0 and box.lower[0] < 0.0
    posture = qpik.PostureTask(panda, cost=1.0)
    posture.set_target(q)  # pulls toward the start, inside the margin
    result = qpik.step(config, [posture], dt=0.01, limits=[limit])
    assert result.dq[0] <= 1e-12
    posture.set_target(qpik.Configuration(panda).q)
    for _ in range(20):
        config.integrate(qpik.step(config, [posture], dt=0.01, limits=[limit]).dq)
    assert config.q[0] <= panda.jnt_range[0, 1] - 0.1


def test_margin_errors(panda: mujoco.MjModel) -> None:
    with pytest.raises(qpik.InvalidParameter, match="margin must be >= 0"):
        qpik.JointPositionLimit(panda, margin=-0.1)
    with pytest.raises(qpik.InvalidParameter, match="leaves no range for joint 'joint4'"):
        qpik.JointPositionLimit(panda, margin=1.6)
