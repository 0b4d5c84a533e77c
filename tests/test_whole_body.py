"""Whole-body IK on the floating humanoid: centre of mass, relative poses, damping, collisions,
speed limits of free and ball joints."""

from __future__ import annotations

import pathlib

import mujoco
import numpy as np
import pytest
from helpers import TASKS, finite_difference, random_q

import qpik

BALL_AND_FREE = """
<mujoco>
  <worldbody>
    <body name="base" pos="0 0 0.5">
      <freejoint name="root"/>
      <geom type="box" size="0.1 0.1 0.05" mass="2"/>
      <body name="upper" pos="0 0 0.05">
        <joint name="shoulder" type="ball"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03" mass="1"/>
        <body name="lower" pos="0 0 0.3">
          <joint name="elbow" axis="0 1 0" range="-2 2"/>
          <joint name="slide" type="slide" axis="0 0 1" range="-0.1 0.1"/>
          <geom name="lower" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
          <site name="tip" pos="0.3 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def humanoid() -> mujoco.MjModel:
    return qpik.load_robot("humanoid")


@pytest.fixture(scope="module")
def ball_and_free() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(BALL_AND_FREE)


def random_pose_q(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    """Random joint values inside the ranges, with random positions and orientations of the
    free joints and random orientations of the ball joints."""
    q = random_q(model, rng)
    for joint in range(model.njnt):
        address = model.jnt_qposadr[joint]
        kind = model.jnt_type[joint]
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            q[address : address + 3] = rng.normal(size=3)
            address += 3
        if kind in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL):
            quaternion = rng.normal(size=4)
            q[address : address + 4] = quaternion / np.linalg.norm(quaternion)
    return q


def random_target(rng: np.random.Generator) -> np.ndarray:
    target = np.eye(4)
    target[:3, :3] = qpik.se3.quaternion_to_rotation(rng.normal(size=4))
    target[:3, 3] = rng.normal(scale=0.3, size=3)
    return target


def feet_tasks(config: qpik.Configuration, cost: float = 10.0) -> list[qpik.PoseTask]:
    tasks = []
    for site in ("left_foot", "right_foot"):
        task = qpik.PoseTask(site, "site", position_cost=cost, orientation_cost=cost)
        task.set_target_from_configuration(config)
        tasks.append(task)
    return tasks


def foot_error(config: qpik.Configuration, feet: list[qpik.PoseTask]) -> float:
    return max(task.goal_error(config)[0] for task in feet)


# Jacobians against finite differences -----------------------------------------------------


@pytest.mark.parametrize("robot", ["humanoid", "quad_panda"])
def test_com_jacobian_matches_finite_differences(robot: str) -> None:
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(3)
    task = qpik.ComTask(cost=[1.0, 2.0, 0.5])
    task.set_target([0.1, -0.2, 0.8])
    for _ in range(5):
        config = qpik.Configuration(model, random_pose_q(model, rng))
        v = rng.normal(size=model.nv)
        expected = finite_difference(task, config, v)
        np.testing.assert_allclose(task.jacobian(config) @ v, expected, atol=1e-7)


def test_com_error_is_the_model_centre_of_mass(humanoid: mujoco.MjModel) -> None:
    config = qpik.Configuration(humanoid)
    data = config.data
    weighted = humanoid.body_mass[:, None] * data.xipos
    com = weighted.sum(axis=0) / humanoid.body_mass.sum()
    task = qpik.ComTask(cost=[1.0, 1.0, 0.0])
    task.set_target(np.add(com, [0.03, -0.04, 0.5]))
    np.testing.assert_allclose(task.error(config), [0.03, -0.04, 0.5], atol=1e-12)
    assert task.goal_error(config) == pytest.approx((0.05, 0.0))  # z carries no weight


@pytest.mark.parametrize("robot", ["humanoid", "ball_and_free"])
def test_relative_pose_jacobian_matches_finite_differences(
    robot: str, humanoid: mujoco.MjModel, ball_and_free: mujoco.MjModel
) -> None:
    model = humanoid if robot == "humanoid" else ball_and_free
    pairs = {
        "humanoid": [
            ("left_hand", "site", "torso", "body"),
            ("left_hand", "site", "right_hand", "site"),
            ("head", "geom", "left_foot", "site"),
        ],
        "ball_and_free": [
            ("tip", "site", "base", "body"),
            ("lower", "geom", "upper", "body"),
            ("base", "body", "tip", "site"),
        ],
    }[robot]
    rng = np.random.default_rng(5)
    for frame, kind, root, root_kind in pairs:
        task = qpik.RelativePoseTask(frame, kind, root, root_kind, 1.0, 1.0)
        task.set_target(random_target(rng))
        for _ in range(3):
            config = qpik.Configuration(model, random_pose_q(model, rng))
            v = rng.normal(size=model.nv)
            expected = finite_difference(task, config, v)
            np.testing.assert_allclose(task.jacobian(config) @ v, expected, atol=1e-6)


def test_relative_pose_error_is_in_the_root_frame(humanoid: mujoco.MjModel) -> None:
    config = qpik.Configuration(humanoid, random_pose_q(humanoid, np.random.default_rng(0)))
    task = qpik.RelativePoseTask("left_hand", "site", "torso", "body", 1.0, 1.0)
    hand, torso = config.frame_pose("left_hand", "site"), config.frame_pose("torso", "body")
    relative = np.linalg.inv(torso) @ hand
    np.testing.assert_allclose(task.relative_pose(config), relative, atol=1e-12)
    target = relative.copy()
    target[:3, 3] += [0.01, -0.02, 0.03]
    task.set_target(target)
    np.testing.assert_allclose(task.error(config), [0.01, -0.02, 0.03, 0, 0, 0], atol=1e-12)
    moved = qpik.Configuration(humanoid, config.q)
    moved.data.qpos[:3] += [0.3, -0.1, 0.2]  # the whole body moves: the relative pose does not
    moved.update(moved.data.qpos)
    np.testing.assert_allclose(task.error(moved), task.error(config), atol=1e-12)


def test_collision_rows_are_the_distance_derivative(humanoid: mujoco.MjModel) -> None:
    limit = qpik.CollisionAvoidanceLimit(
        humanoid,
        [(["left_hand", "left_forearm"], ["head", "chest", "torso", "pelvis"])],
        minimum_distance=0.02,
        detection_distance=2.0,  # every pair gets its rows
    )
    rng = np.random.default_rng(2)
    for _ in range(4):
        q = random_pose_q(humanoid, rng)
        config = qpik.Configuration(humanoid, q)
        rows = limit.inequality(config, 0.01)
        assert rows is not None and rows.labels is not None
        distance_rows = [i for i, label in enumerate(rows.labels) if "step" not in label]
        assert [rows.labels[i] for i in distance_rows] == list(limit.labels)
        v = rng.normal(size=humanoid.nv)
        distances = []
        for sign in (1.0, -1.0):
            moved = q.copy()
            mujoco.mj_integratePos(humanoid, moved, v, sign * 1e-6)
            distances.append(limit.distances(qpik.Configuration(humanoid, moved)))
        rate = (distances[0] - distances[1]) / 2e-6
        np.testing.assert_allclose(-rows.matrix[distance_rows] @ v, rate, atol=1e-5)


def test_collision_rows_against_a_plane_are_each_points_distance_derivative(
    humanoid: mujoco.MjModel,
) -> None:
    limit = qpik.CollisionAvoidanceLimit(  # a capsule, a sphere and a box
        humanoid,
        [(["right_hand", "head", "left_foot"], ["floor"])],
        minimum_distance=-10.0,  # far below: each row's right-hand side is its distance + 10
        detection_distance=10.0,
    )
    rng = np.random.default_rng(3)

    def point_rows(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        rows = limit.inequality(qpik.Configuration(humanoid, q), 0.01)
        assert rows is not None and rows.labels is not None
        keep = [i for i, label in enumerate(rows.labels) if "step" not in label]
        return rows.matrix[keep], rows.vector[keep] - 10.0, tuple(rows.labels[i] for i in keep)

    for _ in range(4):
        q = random_pose_q(humanoid, rng)
        matrix, distances, labels = point_rows(q)
        assert len(labels) == 2 + 1 + 8
        closest = limit.distances(qpik.Configuration(humanoid, q))
        for pair, label in enumerate(limit.labels):  # the least point is the geoms' distance
            mine = [d for d, name in zip(distances, labels, strict=True) if name.startswith(label)]
            assert min(mine) == pytest.approx(closest[pair], abs=1e-12)
        v = rng.normal(size=humanoid.nv)
        moved = []
        for sign in (1.0, -1.0):
            q_moved = q.copy()
            mujoco.mj_integratePos(humanoid, q_moved, v, sign * 1e-6)
            moved_rows = point_rows(q_moved)
            assert moved_rows[2] == labels
            moved.append(moved_rows[1])
        rate = (moved[0] - moved[1]) / 2e-6
        np.testing.assert_allclose(-matrix @ v, rate, atol=1e-5)


# DampingTask ------------------------------------------------------------------------------


def test_damping_step_is_the_closed_form(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    target = config.frame_pose("ee")
    target[:3, 3] += [0.05, -0.03, 0.02]
    ee = qpik.PoseTask("ee", "site")
    ee.set_target(target)
    cost = np.linspace(0.1, 2.0, panda.nv)
    damping = qpik.DampingTask(panda, cost)
    assert damping.goal_error(config) is None
    result = qpik.step(config, [ee, damping], dt=0.01, damping=1e-2)
    jacobian, error = ee.jacobian(config), ee.error(config)
    hessian = jacobian.T @ jacobian + np.diag(cost**2) + 1e-4 * np.eye(panda.nv)
    np.testing.assert_allclose(result.dq, np.linalg.solve(hessian, jacobian.T @ error), atol=1e-9)


def test_damping_holds_back_its_dof(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    target = config.frame_pose("ee")
    target[:3, 3] += [0.05, -0.03, 0.02]
    ee = qpik.PoseTask("ee", "site")
    ee.set_target(target)
    free = qpik.step(config, [ee], dt=0.01).dq
    cost = np.zeros(panda.nv)
    cost[0] = 5.0
    damped = qpik.step(config, [ee, qpik.DampingTask(panda, cost)], dt=0.01).dq
    assert abs(damped[0]) < 0.2 * abs(free[0])


# JointVelocityLimit on free and ball joints ------------------------------------------------


def test_velocity_limit_of_free_and_ball_joints(ball_and_free: mujoco.MjModel) -> None:
    limit = qpik.JointVelocityLimit(
        ball_and_free, {"root": (0.5, np.float32(2.0)), "shoulder": 3, "elbow": np.float64(4.0)}
    )
    np.testing.assert_array_equal(limit.dofs, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9])
    np.testing.assert_allclose(limit.max_velocity, [0.5] * 3 + [2.0] * 3 + [3.0] * 3 + [4.0])
    bounds = limit.bounds(qpik.Configuration(ball_and_free), 0.1)
    np.testing.assert_allclose(bounds.upper, [0.05] * 3 + [0.2] * 3 + [0.3] * 3 + [0.4])
    dq = np.zeros(ball_and_free.nv)
    dq[1] = 0.06
    assert limit.speed_violation(dq, 0.1) == pytest.approx(0.01)
    assert limit.violation(ball_and_free.qpos0, dq, 0.1)["speed/lim"] == pytest.approx(1.2)


def test_scalar_velocity_limit_is_hinges_and_slides_only(ball_and_free: mujoco.MjModel) -> None:
    for value in (2.0, np.float32(2.0), np.int64(2)):
        limit = qpik.JointVelocityLimit(ball_and_free, value)  # type: ignore[arg-type]
        np.testing.assert_array_equal(limit.dofs, [9, 10])  # elbow, slide
        np.testing.assert_allclose(limit.max_velocity, [2.0, 2.0])


def test_velocity_limit_errors_for_free_and_ball_joints(ball_and_free: mujoco.MjModel) -> None:
    with pytest.raises(qpik.InvalidParameter, match=r"free joint's: give \(linear"):
        qpik.JointVelocityLimit(ball_and_free, {"root": 1.0})
    with pytest.raises(qpik.InvalidParameter, match="must be a number"):
        qpik.JointVelocityLimit(ball_and_free, {"shoulder": (1.0, 2.0)})
    with pytest.raises(qpik.InvalidParameter, match=">= 0"):
        qpik.JointVelocityLimit(ball_and_free, {"root": (1.0, -2.0)})
    with pytest.raises(qpik.InvalidJoint, match="'root', 'shoulder', 'elbow', 'slide'"):
        qpik.JointVelocityLimit(ball_and_free, {"wrist": 1.0})
    with pytest.raises(qpik.InvalidParameter, match="mapping"):
        qpik.JointVelocityLimit(ball_and_free, np.bool_(True))  # type: ignore[arg-type]


def test_humanoid_carries_its_base_speed(humanoid: mujoco.MjModel) -> None:
    limit = qpik.JointVelocityLimit(humanoid)
    np.testing.assert_array_equal(limit.dofs, np.arange(humanoid.nv))
    np.testing.assert_allclose(limit.max_velocity[:6], [1.5] * 3 + [4.0] * 3)


# The humanoid, whole body ------------------------------------------------------------------


def test_humanoid_model(humanoid: mujoco.MjModel) -> None:
    config = qpik.Configuration(humanoid)
    assert humanoid.nv >= 33 and humanoid.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    for site in ("left_foot", "right_foot"):
        assert abs(config.frame_pose(site, "site")[2, 3]) < 1e-6
    assert humanoid.body_subtreemass[0] == pytest.approx(35.0, abs=0.5)
    for name in ("left_hand", "right_hand"):
        assert config.frame_pose(name, "site")[2, 3] > 0.3
    assert mujoco.mj_name2id(humanoid, mujoco.mjtObj.mjOBJ_GEOM, "head") >= 0


def test_feet_held_while_the_com_moves_and_a_hand_reaches(humanoid: mujoco.MjModel) -> None:
    config = qpik.Configuration(humanoid)
    feet = feet_tasks(config)
    com = qpik.ComTask(cost=[1.0, 1.0, 0.0], gain=0.1)
    start_com = config.data.subtree_com[0].copy()
    com.set_target(np.add(start_com, [0.0, 0.06, 0.0]))
    hand = qpik.PoseTask("right_hand", "site", position_cost=1.0, orientation_cost=0.0, gain=0.1)
    reach = config.frame_pose("right_hand", "site")
    reach[:3, 3] += [0.25, 0.0, 0.3]
    hand.set_target(reach)
    posture = qpik.PostureTask(humanoid, cost=1e-2)
    speed = qpik.JointVelocityLimit(humanoid)
    limits = [qpik.JointPositionLimit(humanoid), speed]
    dt = 0.01
    for _ in range(250):  # gains of 0.1: the feet drift by second-order terms of big steps
        result = qpik.step(config, [*feet, com, hand, posture], dt, limits)
        assert np.all(np.abs(result.dq[:3]) <= 1.5 * dt + 1e-9)  # the base's own bound
        assert np.all(np.abs(result.dq[3:6]) <= 4.0 * dt + 1e-9)
        assert speed.speed_violation(result.dq, dt) <= 1e-9
        config.integrate(result.dq)
        assert np.linalg.norm(config.data.qpos[3:7]) == pytest.approx(1.0, abs=1e-12)
        assert foot_error(config, feet) <= 1e-3
    moved = config.data.subtree_com[0] - start_com
    assert np.linalg.norm(moved[:2] - [0.0, 0.06]) < 1e-3
    assert hand.goal_error(config)[0] < 1e-3


def test_collision_margin_held_with_the_hand_pulled_into_the_face(
    humanoid: mujoco.MjModel,
) -> None:
    config = qpik.Configuration(humanoid)
    feet = feet_tasks(config)
    hand = qpik.RelativePoseTask("left_hand", "site", "head", "geom", 1.0, 0.0)
    hand.set_target(np.eye(4))  # the centre of the head
    margin = qpik.CollisionAvoidanceLimit(
        humanoid,
        [(["left_hand", "left_forearm"], ["head", "chest", "torso", "pelvis"])],
        minimum_distance=0.02,
        detection_distance=0.1,
    )
    limits = [qpik.JointPositionLimit(humanoid), qpik.JointVelocityLimit(humanoid), margin]
    tasks = [*feet, hand, qpik.PostureTask(humanoid, cost=1e-2)]
    closest = np.inf
    for _ in range(200):
        result = qpik.step(config, tasks, 0.01, limits)
        assert margin.violation(config.q, result.dq, 0.01)["collision [m]"] <= 1e-3
        config.integrate(result.dq)
        closest = min(closest, float(margin.distances(config).min()))
    assert closest >= 0.019
    hand_to_head = margin.distances(config)[margin.labels.index("left_hand–head")]
    assert hand_to_head < 0.021  # the hand came up to the margin


@pytest.mark.parametrize("strict", [False, True])
def test_collision_margin_held_with_the_hand_pulled_into_the_floor(
    humanoid: mujoco.MjModel, strict: bool
) -> None:
    """Before: the row at the hand capsule's lower end let its other end dip below the margin
    as the hand lay flat, 4.6 mm (feet weighted) or 6.3 mm (feet at a higher priority)."""
    config = qpik.Configuration(humanoid)
    feet = feet_tasks(config)  # priority 0
    hand = qpik.PoseTask("right_hand", "site", 1.0, 0.0, priority=int(strict))
    hand.set_target(qpik.pose([0.3, -0.2, -0.2]))  # under the floor
    floor = qpik.CollisionAvoidanceLimit(
        humanoid, [(["right_hand", "right_forearm"], ["floor"])], 0.05, detection_distance=0.1
    )
    limits = [qpik.JointPositionLimit(humanoid), qpik.JointVelocityLimit(humanoid), floor]
    tasks = [*feet, hand, qpik.PostureTask(humanoid, cost=1e-2, priority=int(strict))]
    closest = np.inf
    for _ in range(200):
        config.integrate(qpik.step(config, tasks, 0.01, limits).dq)
        closest = min(closest, float(floor.distances(config).min()))
    assert closest >= 0.0495
    assert floor.distances(config)[floor.labels.index("right_hand–floor")] < 0.051  # on it


def test_relative_target_met_while_the_torso_moves(humanoid: mujoco.MjModel) -> None:
    config = qpik.Configuration(humanoid)
    feet = feet_tasks(config)
    hand = qpik.RelativePoseTask("left_hand", "site", "torso", "body", 1.0, 1.0)
    raised = qpik.Configuration(humanoid)
    for joint, value in (("left_shoulder_pitch", -0.9), ("left_elbow", -1.2)):
        raised.data.qpos[humanoid.joint(joint).qposadr[0]] = value
    raised.update(raised.data.qpos)
    hand.set_target(hand.relative_pose(raised))  # the hand raised in front of the chest
    torso = qpik.PoseTask("torso", "body", position_cost=0.0, orientation_cost=1.0, gain=0.2)
    start = config.frame_pose("torso", "body")
    posture = qpik.PostureTask(humanoid, cost=1e-2)
    limits = [qpik.JointPositionLimit(humanoid), qpik.JointVelocityLimit(humanoid)]
    errors, turns = [], []
    for i in range(200):
        turned = start.copy()
        turned[:3, :3] = start[:3, :3] @ qpik.se3.quaternion_to_rotation(
            [np.cos(0.2 * np.sin(i / 20)), 0.0, 0.0, np.sin(0.2 * np.sin(i / 20))]
        )
        torso.set_target(turned)
        result = qpik.step(config, [*feet, hand, torso, posture], 0.01, limits)
        config.integrate(result.dq)
        errors.append(hand.goal_error(config)[0])
        rotation = config.frame_pose("torso", "body")[:3, :3]
        turns.append(np.linalg.norm(qpik.se3.orientation_error(rotation, start[:3, :3])))
    assert max(errors[100:]) <= 1e-3
    assert max(turns[100:]) > 0.2  # [rad]: the torso turned while the hand kept its place in it


# Errors ------------------------------------------------------------------------------------


def test_whole_body_errors(humanoid: mujoco.MjModel) -> None:
    config = qpik.Configuration(humanoid)
    with pytest.raises(qpik.InvalidTarget, match="ComTask has no target"):
        qpik.ComTask().error(config)
    with pytest.raises(qpik.InvalidTarget, match="no target"):
        qpik.RelativePoseTask("left_hand", "site", "torso", "body").error(config)
    with pytest.raises(qpik.InvalidTarget, match="last row"):
        qpik.RelativePoseTask("left_hand", "site", "torso", "body").set_target(np.zeros((4, 4)))
    with pytest.raises(qpik.InvalidFrame, match="no site named 'hand'"):
        qpik.RelativePoseTask("hand", "site", "torso", "body").error(config)
    with pytest.raises(qpik.InvalidParameter, match="root kind"):
        qpik.RelativePoseTask("left_hand", "site", "torso", "joint")  # type: ignore[arg-type]
    with pytest.raises(qpik.InvalidFrame, match=r"no geom or body named 'nose'.*'head'"):
        qpik.CollisionAvoidanceLimit(humanoid, [(["left_hand"], ["nose"])])
    with pytest.raises(qpik.InvalidParameter, match="make no pair"):
        qpik.CollisionAvoidanceLimit(humanoid, [(["left_hand"], ["left_forearm"])])
    with pytest.raises(qpik.InvalidParameter, match="detection_distance"):
        qpik.CollisionAvoidanceLimit(humanoid, [(["left_hand"], ["head"])], 0.05, 0.01)
    with pytest.raises(qpik.InvalidParameter, match="list of geom or body names"):
        qpik.CollisionAvoidanceLimit(humanoid, [("left_hand", ["head"])])
    with pytest.raises(qpik.InvalidShape, match="shape"):
        qpik.ComTask().set_target([0.0, 0.0])


def test_collision_limit_resolves_bodies_and_reports_the_violation(
    humanoid: mujoco.MjModel, ball_and_free: mujoco.MjModel
) -> None:
    by_body = qpik.CollisionAvoidanceLimit(ball_and_free, [(["lower"], ["base", "upper"])])
    assert by_body.labels == ("lower–geom 0",)  # body base's box; upper is lower's parent
    named = qpik.CollisionAvoidanceLimit(humanoid, [(["left_hand"], ["head"])])
    assert named.labels == ("left_hand–head",)  # a geom's name wins over its body's (and neck)
    limit = qpik.CollisionAvoidanceLimit(humanoid, [(["left_hand"], ["torso", "chest"])])
    config = qpik.Configuration(humanoid)
    assert limit.inequality(config, 0.01) is None  # the hand hangs far from the torso
    assert limit.violation(config.q, np.zeros(humanoid.nv), 0.01) == {"collision [m]": 0.0}
    pulled = qpik.RelativePoseTask("left_hand", "site", "chest", "geom", 1.0, 0.0)
    pulled.set_target(np.eye(4))
    speed = [qpik.JointVelocityLimit(humanoid, 1.0)]
    for _ in range(300):  # into the chest, without the limit, until a step ends below the margin
        q, dq = config.q, qpik.step(config, [pulled], 0.01, speed).dq
        config.integrate(dq)
        excess = limit.minimum_distance - float(limit.distances(config).min())
        assert limit.violation(q, dq, 0.01)["collision [m]"] == pytest.approx(max(excess, 0.0))
        if excess > 0.0:
            break
    assert excess > 0.0


def test_humanoid_reach_scenario_converges() -> None:
    from qpik.experiments.scenario import load_scenario

    scenario = load_scenario(TASKS / "humanoid_reach.toml")
    result = scenario.run()
    assert result.converged
    collision = next(
        limit for limit in scenario.limits if isinstance(limit, qpik.CollisionAvoidanceLimit)
    )
    for q, dq in zip(result.trajectory, result.displacements, strict=False):
        assert collision.violation(q, dq, scenario.dt)["collision [m]"] <= 1e-3


def test_a_free_joints_binding_bounds_are_named_by_axis() -> None:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    pelvis = qpik.PoseTask("pelvis", "body", orientation_cost=0.0)
    target = config.frame_pose("pelvis", "body")
    target[:3, 3] += [0.5, 0.0, 0.0]
    pelvis.set_target(target)
    result = qpik.step(config, [pelvis], dt=0.01, limits=[qpik.JointVelocityLimit(model)])
    assert "root[0] upper (JointVelocityLimit)" in [str(a) for a in result.active]


PAIRS_BY_RULE = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="A">
      <joint type="hinge" axis="0 0 1"/>
      <geom name="a" type="sphere" size="0.05"/>
      <geom name="a2" type="sphere" size="0.05" pos="0.1 0 0"/>
      <body name="B" pos="0 0 0.3">
        <joint type="hinge" axis="0 1 0"/>
        <geom name="b" type="capsule" fromto="0 0 0 0 0 0.2" size="0.03"/>
        <body name="C" pos="0 0 0.3">
          <joint type="hinge" axis="0 1 0"/>
          <geom name="c" type="sphere" size="0.04" group="2"/>
          <geom name="c_visual" type="sphere" size="0.04" contype="0" conaffinity="0" group="3"/>
          <body name="D" pos="0 0 0.2">
            <joint type="hinge" axis="1 0 0"/>
            <geom name="d" type="sphere" size="0.03" contype="2" conaffinity="2" group="2"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_collision_pairs_by_rule_give_the_expected_pairs() -> None:
    model = mujoco.MjModel.from_xml_string(PAIRS_BY_RULE)

    def labels(pairs: object, **options: object) -> tuple[str, ...]:
        return qpik.CollisionAvoidanceLimit(model, pairs, **options).labels  # type: ignore[arg-type]

    # the floor is the world's; a–a2 and c–c_visual share a body, A–B, B–C, C–D are parent and
    # child; c_visual (contype 0) and d (contype 2) collide with none of a, a2, b
    assert labels("self") == ("a–c", "a2–c")
    unfiltered = ("a–c", "a–c_visual", "a–d", "a2–c", "a2–c_visual", "a2–d", "b–d")
    assert labels("self", filter_contacts=False) == unfiltered
    assert labels([(["d"], ["B"])]) == ("d–b",)  # B stands for its subtree: b, c, c_visual, d
    assert labels([(["floor"], ["B"])]) == ("floor–b", "floor–c", "floor–c_visual", "floor–d")
    by_group = ("c–floor", "c–a", "c–a2", "d–floor", "d–a", "d–a2", "d–b")  # c–b: child, parent
    assert labels([({"group": 2}, {"group": 0})]) == by_group
    assert labels(["self", (["d"], ["B"]), (["c"], ["a"])]) == ("a–c", "a2–c", "d–b")
    with pytest.raises(qpik.InvalidParameter, match=r"no geom in group 7.*\[0, 2, 3\]"):
        labels([({"group": 7}, ["a"])])
    with pytest.raises(qpik.InvalidParameter, match="a geom group is"):
        labels([({"groups": 2}, ["a"])])
    with pytest.raises(qpik.InvalidParameter, match='"self" or'):
        labels(["others"])
    with pytest.raises(qpik.InvalidFrame, match=r"no geom or body named 'E'.*'B'"):
        labels([(["E"], ["a"])])


def test_self_collision_pairs_on_the_humanoid(humanoid: mujoco.MjModel) -> None:
    limit = qpik.CollisionAvoidanceLimit(humanoid, "self")
    bodies = humanoid.geom_bodyid
    parent = humanoid.body_parentid
    expected = {
        (a, b)
        for a in range(humanoid.ngeom)
        for b in range(a + 1, humanoid.ngeom)
        if 0 not in (bodies[a], bodies[b])
        and bodies[a] != bodies[b]
        and parent[bodies[a]] != bodies[b]
        and parent[bodies[b]] != bodies[a]
    }
    assert set(limit.geom_pairs) == expected and len(limit.geom_pairs) == len(expected)
    named = {frozenset(label.split("–")) for label in limit.labels}
    assert not any("floor" in pair for pair in named)
    assert {"left_hand", "chest"} in named and {"chest", "left_upper_arm"} not in named


def test_self_collision_keeps_the_arms_out_of_the_body(humanoid: mujoco.MjModel) -> None:
    config = qpik.Configuration(humanoid)
    hands = []
    for side in ("left", "right"):
        hand = qpik.RelativePoseTask(f"{side}_hand", "site", "chest", "geom", 1.0, 0.0)
        hand.set_target(np.eye(4))  # both hands into the centre of the chest
        hands.append(hand)
    margin = qpik.CollisionAvoidanceLimit(humanoid, "self", 0.02, 0.1)
    limits = [qpik.JointPositionLimit(humanoid), qpik.JointVelocityLimit(humanoid), margin]
    tasks = [*feet_tasks(config), *hands, qpik.PostureTask(humanoid, cost=1e-2)]
    closest = np.inf
    for _ in range(100):
        result = qpik.step(config, tasks, 0.01, limits)
        assert margin.violation(config.q, result.dq, 0.01)["collision [m]"] <= 1e-3
        config.integrate(result.dq)
        closest = min(closest, float(margin.distances(config).min()))
    assert closest >= 0.019
    hand_to_chest = [margin.labels.index(f"chest–{side}_hand") for side in ("left", "right")]
    assert max(margin.distances(config)[hand_to_chest]) < 0.03  # the hands came up to it


def test_scenario_files_take_collision_pairs_by_rule(
    humanoid: mujoco.MjModel, tmp_path: pathlib.Path
) -> None:
    from qpik.experiments.scenario import load_scenario

    text = (TASKS / "humanoid_reach.toml").read_text()
    old = next(line for line in text.splitlines() if line.startswith("pairs = "))
    rules = 'pairs = ["self", [{group = 0}, ["head"]]]\nfilter_contacts = false'
    path = tmp_path / "rules.toml"
    path.write_text(text.replace(old, rules))
    loaded = next(
        limit
        for limit in load_scenario(path).limits
        if isinstance(limit, qpik.CollisionAvoidanceLimit)
    )
    direct = qpik.CollisionAvoidanceLimit(
        humanoid, ["self", ({"group": 0}, ["head"])], filter_contacts=False
    )
    assert loaded.geom_pairs == direct.geom_pairs
    assert "floor–head" in loaded.labels


def test_collision_pairs_leave_out_bodies_fixed_together() -> None:
    model = mujoco.MjModel.from_xml_string("""
<mujoco><worldbody>
  <body name="table"><geom name="top" type="box" size="0.5 0.5 0.02"/>
    <body name="leg"><geom name="leg" type="box" size="0.02 0.02 0.3" pos="0 0 -0.3"/></body>
  </body>
  <body name="shelf" pos="1 0 0"><geom name="shelf" type="box" size="0.2 0.2 0.02"/></body>
  <body name="arm" pos="0 0 1"><joint type="hinge"/>
    <geom name="arm" type="sphere" size="0.05"/></body>
</worldbody></mujoco>""")
    limit = qpik.CollisionAvoidanceLimit(model, "self")
    assert limit.labels == ("top–arm", "leg–arm", "shelf–arm")  # no step moves top from shelf
    with pytest.raises(qpik.InvalidParameter, match="fixed together"):
        qpik.CollisionAvoidanceLimit(model, [(["leg"], ["shelf"])])
