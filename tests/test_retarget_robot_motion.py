"""qpik.retarget's RobotMotion (saving in .npz and GMR's pickle layout), contacts and metrics."""

from __future__ import annotations

import pickle
from pathlib import Path

import mujoco
import numpy as np
import pytest

import qpik
from qpik.retarget import Motion, RobotMotion, contacts, metrics
from qpik.retarget.mapping import Mapping, parse_mapping
from qpik.retarget.metrics import geom_lowest_points, self_collision_rules
from qpik.retarget.robot_motion import GMR_KEYS

IDENTITY = [1.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def humanoid() -> mujoco.MjModel:
    return qpik.load_robot("humanoid")


def walking(model: mujoco.MjModel, frames: int = 20, speed: float = 0.5) -> np.ndarray:
    """``(T, nq)``: the home pose moving forward at ``speed`` [m/s] at 30 frames/s, the knees
    and elbows swinging."""
    qpos = np.tile(model.key("home").qpos, (frames, 1))
    qpos[:, 0] = speed * np.arange(frames) / 30
    for joint in ("left_elbow", "right_elbow"):
        qpos[:, model.joint(joint).qposadr[0]] += 0.3 * np.sin(np.arange(frames) / 5)
    return qpos


def robot_keypoints(model: mujoco.MjModel, qpos: np.ndarray, fps: float) -> Motion:
    """The robot's own bodies as a motion: a source the robot matches exactly."""
    data = mujoco.MjData(model)
    names = tuple(model.body(b).name for b in range(1, model.nbody))
    positions = np.empty((len(qpos), len(names), 3))
    orientations = np.empty((len(qpos), len(names), 4))
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        positions[t], orientations[t] = data.xpos[1:], data.xquat[1:]
    return Motion(names, positions, orientations, fps, "robot")


def identity_mapping(model: mujoco.MjModel) -> Mapping:
    table = {
        model.body(b).name: [model.body(b).name, 1.0, 1.0, [0.0, 0.0, 0.0], IDENTITY]
        for b in range(1, model.nbody)
    }
    return parse_mapping(
        {"robot_root_name": "pelvis", "human_root_name": "pelvis", "ik_match_table1": table}
    )


def test_a_robot_motion_splits_qpos_and_round_trips_through_npz(
    humanoid: mujoco.MjModel, tmp_path: Path
) -> None:
    qpos = walking(humanoid)
    motion = RobotMotion.from_qpos(humanoid, qpos, 30.0)
    assert motion.frames == 20 and len(motion.joint_names) == humanoid.njnt - 1
    np.testing.assert_array_equal(motion.root_pos, qpos[:, :3])
    np.testing.assert_array_equal(motion.root_rot, qpos[:, 3:7])
    np.testing.assert_array_equal(motion.dof_pos, qpos[:, 7:])
    assert motion.joint_names[0] == "left_hip_pitch"
    again = RobotMotion.load(motion.save(tmp_path / "walk.npz"))
    np.testing.assert_array_equal(again.qpos, qpos)
    assert again.joint_names == motion.joint_names and again.fps == 30.0


def test_the_pickle_has_gmr_s_keys_and_its_xyzw_root_rotation(
    humanoid: mujoco.MjModel, tmp_path: Path
) -> None:
    qpos = walking(humanoid)
    qpos[:, 3:7] = [np.cos(0.2), 0.0, 0.0, np.sin(0.2)]  # a yaw: w and z differ
    motion = RobotMotion.from_qpos(humanoid, qpos, 30.0)
    path = motion.save(tmp_path / "walk.pkl", model=humanoid)
    with open(path, "rb") as stream:
        data = pickle.load(stream)
    assert set(GMR_KEYS) <= set(data) and data["fps"] == 30.0
    np.testing.assert_array_equal(data["root_rot"], qpos[:, [4, 5, 6, 3]])
    np.testing.assert_array_equal(data["dof_pos"], qpos[:, 7:])
    # local_body_pos: the bodies with the root at the origin, unturned (GMR's dataset script)
    assert data["link_body_list"][0] == "pelvis"
    assert data["local_body_pos"].shape == (20, humanoid.nbody - 1, 3)
    np.testing.assert_allclose(data["local_body_pos"][:, 0], 0.0)
    np.testing.assert_allclose(data["local_body_pos"][0, 1], [0.0, 0.1, -0.05], atol=1e-12)
    again = RobotMotion.load(path)
    np.testing.assert_allclose(again.qpos, qpos, atol=1e-15)
    bare = RobotMotion.load(motion.save(tmp_path / "bare.pkl"))
    np.testing.assert_allclose(bare.qpos, qpos, atol=1e-15)


def test_a_robot_motion_needs_a_floating_base_and_matching_shapes(
    humanoid: mujoco.MjModel, tmp_path: Path
) -> None:
    with pytest.raises(qpik.InvalidJoint, match="floating base"):
        RobotMotion.from_qpos(qpik.load_robot("panda"), np.zeros((3, 9)), 30.0)
    with pytest.raises(qpik.InvalidParameter, match=r"shape \(T, 38\)"):
        RobotMotion.from_qpos(humanoid, np.zeros((3, 37)), 30.0)
    with pytest.raises(qpik.InvalidOutput, match=r"\.npz or \.pkl"):
        RobotMotion.from_qpos(humanoid, walking(humanoid), 30.0).save(tmp_path / "walk.csv")
    (tmp_path / "junk.pkl").write_bytes(pickle.dumps({"fps": 30}))
    with pytest.raises(qpik.InvalidMotion, match="not a robot motion"):
        RobotMotion.load(tmp_path / "junk.pkl")


def test_a_source_made_from_the_robot_gives_zero_error_and_no_excess(
    humanoid: mujoco.MjModel,
) -> None:
    qpos = walking(humanoid)
    source = robot_keypoints(humanoid, qpos, 30.0)
    mapping = identity_mapping(humanoid)
    result = metrics(RobotMotion.from_qpos(humanoid, qpos, 30.0), humanoid, source, mapping)
    assert result.frames == 20 and result.position_error_max < 1e-12
    assert set(result.keypoint_errors) == set(mapping.robot_bodies)
    assert result.range_excess == 0.0 and result.speed_excess == 0.0
    assert result.floor_penetration < 1e-6 and result.floor_frames == 0.0
    assert result.self_penetration == 0.0 and result.skating_frames == 0.0
    assert set(result.as_dict()) == set(result.UNITS)


def test_sinking_overreaching_and_jumping_joints_are_measured(humanoid: mujoco.MjModel) -> None:
    qpos = walking(humanoid)
    source = robot_keypoints(humanoid, qpos, 30.0)
    qpos[:, 2] -= 0.05  # the soles 5 cm below the floor
    knee = humanoid.joint("right_knee").qposadr[0]  # flexing: the sole stays at its height
    qpos[7, knee] = humanoid.joint("right_knee").range[1] + 0.12
    result = metrics(
        RobotMotion.from_qpos(humanoid, qpos, 30.0), humanoid, source, identity_mapping(humanoid)
    )
    assert result.floor_penetration == pytest.approx(0.05, abs=1e-6)
    assert result.floor_frames == 1.0
    assert result.range_excess == pytest.approx(0.12)
    # the knee's jump in and out of frame 7 at 30 frames/s, against its 12 rad/s
    jump = 30 * abs(qpos[7, knee] - qpos[6, knee])
    assert result.speed_excess == pytest.approx(jump - 12.0)


def test_an_arm_into_the_torso_is_self_penetration(humanoid: mujoco.MjModel) -> None:
    qpos = walking(humanoid, speed=0.0)
    source = robot_keypoints(humanoid, qpos, 30.0)
    qpos[:, humanoid.joint("left_shoulder_pitch").qposadr[0]] = 0.0
    qpos[:, humanoid.joint("left_shoulder_roll").qposadr[0]] = -1.5  # across the body
    result = metrics(
        RobotMotion.from_qpos(humanoid, qpos, 30.0), humanoid, source, identity_mapping(humanoid)
    )
    assert result.self_penetration > 0.02 and result.self_frames == 1.0
    arms, others = self_collision_rules(humanoid)[0]
    assert {"left_hand", "right_forearm"} <= set(arms) and "head" not in arms + others
    assert {"torso", "chest", "pelvis", "left_shin"} <= set(others)


def test_a_sole_sliding_under_a_planted_source_foot_is_skating(humanoid: mujoco.MjModel) -> None:
    planted = robot_keypoints(humanoid, walking(humanoid, speed=0.0), 30.0)
    moving = walking(humanoid, speed=0.5)
    result = metrics(
        RobotMotion.from_qpos(humanoid, moving, 30.0), humanoid, planted, identity_mapping(humanoid)
    )
    assert result.foot_skating == pytest.approx(0.5, rel=1e-6)
    assert result.skating_frames == 1.0
    slow = metrics(
        RobotMotion.from_qpos(humanoid, walking(humanoid, speed=0.2), 30.0),
        humanoid,
        planted,
        identity_mapping(humanoid),
    )
    assert slow.skating_frames == 0.0 and slow.foot_skating == pytest.approx(0.2, rel=1e-6)


def test_contacts_need_a_low_and_slow_foot() -> None:
    frames = 30
    heights = np.where(np.arange(frames) < 10, 0.05, 0.3)
    x = np.where(np.arange(frames) < 20, 0.0, np.arange(frames) * 0.1)
    positions = np.stack([np.stack([x, np.zeros(frames), heights], 1)], 1)
    positions[20:, 0, 2] = 0.05  # low again, but sliding at 3 m/s
    motion = Motion(("foot",), positions, np.tile(IDENTITY, (frames, 1, 1)), 30.0)
    touching = contacts(motion, ["foot"])[:, 0]
    assert touching[:9].all() and not touching[11:].any()
    with pytest.raises(qpik.InvalidParameter, match="height must be a positive number"):
        contacts(motion, ["foot"], height=0.0)
    with pytest.raises(qpik.InvalidMotion, match="no keypoint named 'toe'"):
        contacts(motion, ["toe"])


PRIMITIVES = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="shapes" pos="0 0 1">
      <freejoint/>
      <geom type="sphere" size="0.1" pos="0.3 0 0"/>
      <geom type="capsule" size="0.05 0.2" pos="0 0.3 0" euler="0.4 0.2 0"/>
      <geom type="cylinder" size="0.08 0.15" pos="0 -0.3 0" euler="0.3 0.7 0.1"/>
      <geom type="ellipsoid" size="0.1 0.05 0.2" pos="-0.3 0 0" euler="0.5 0 0.9"/>
      <geom type="box" size="0.1 0.2 0.05" pos="0 0 0.3" euler="0.2 0.6 0.3"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_the_lowest_point_of_each_primitive_is_its_distance_to_the_floor() -> None:
    model = mujoco.MjModel.from_xml_string(PRIMITIVES)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        data.qpos[3:7] = rng.normal(size=4)
        data.qpos[3:7] /= np.linalg.norm(data.qpos[3:7])
        mujoco.mj_kinematics(model, data)
        lowest = geom_lowest_points(model, data)
        for geom in range(1, model.ngeom):
            distance = mujoco.mj_geomDistance(model, data, 0, geom, 10.0, None)
            assert lowest[geom] == pytest.approx(distance, abs=1e-6)
