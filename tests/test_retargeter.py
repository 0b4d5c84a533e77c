"""Retargeter: human clips onto the humanoid under hard limits, in the compiled core."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import qpik
from qpik.retarget import Retargeter, quaternion
from qpik.retarget.mapping import Entry, Mapping, load_mapping
from qpik.retarget.motion import Motion
from qpik.retarget.retargeter import SHOULDER_POSTURE, creep
from qpik.retarget.shoulders import near_angles, shoulders

pytest.importorskip("pybullet_data", reason="the DeepMimic clips come with pybullet")


@pytest.fixture(scope="module")
def humanoid():
    return qpik.load_robot("humanoid")


@pytest.fixture(scope="module")
def walk() -> Motion:
    clip = next(c for c in qpik.retarget.deepmimic_clips() if c.stem == "humanoid3d_walk")
    return qpik.retarget.load_motion(clip)


@pytest.fixture(scope="module")
def mapping() -> Mapping:
    return load_mapping("deepmimic_to_humanoid")


def _yawed(motion: Motion, angle: float) -> Motion:
    """The motion turned by ``angle`` [rad] about the world's z axis."""
    turn = quaternion.about_axis(np.array([0.0, 0.0, 1.0]), np.array(angle))
    rotation = quaternion.to_matrix(turn)
    orientations = quaternion.multiply(
        np.broadcast_to(turn, motion.orientations.shape), motion.orientations
    )
    return Motion(motion.names, motion.positions @ rotation.T, orientations, motion.fps, "turned")


def _keypoint_errors(model, robot_motion, retargeter: Retargeter, motion: Motion) -> np.ndarray:
    """Each frame's mean position error [m] of the mapped bodies against their targets."""
    targets = retargeter.targets(retargeter.mapping.scaled(motion))
    config = qpik.Configuration(model)
    errors = []
    for frame, q in enumerate(robot_motion.qpos):
        config.update(q)
        errors.append(
            np.mean(
                [
                    np.linalg.norm(
                        config.frame_pose(task.frame, "body")[:3, 3] - rows[frame][:3, 3]
                    )
                    for task, rows in targets.items()
                ]
            )
        )
    return np.array(errors)


def test_every_task_and_limit_takes_the_compiled_path(humanoid, mapping) -> None:
    retargeter = Retargeter(humanoid, mapping)
    tasks = [*retargeter.stance.values(), *retargeter.tasks, retargeter.smoothness]
    tasks.append(retargeter.posture)
    names = {type(limit).__name__ for limit in retargeter.limits}
    assert names == {
        "JointPositionLimit",
        "JointVelocityLimit",
        "FloorLimit",
        "CollisionAvoidanceLimit",
    }
    assert qpik.compiled.eligible(tasks, retargeter.limits)


def test_a_clip_keeps_the_ranges_the_speeds_the_floor_and_the_stance(
    humanoid, mapping, walk
) -> None:
    retargeter = Retargeter(humanoid, mapping)
    robot = retargeter.run(walk)
    assert robot.qpos.shape == (walk.frames, humanoid.nq)
    quality = robot.metrics
    assert quality is not None and quality.frames_per_second == retargeter.frames_per_second
    assert quality.range_excess == 0.0
    assert quality.speed_excess is not None and quality.speed_excess <= 1e-9
    assert quality.floor_penetration < 0.01
    assert quality.self_penetration < 0.005
    contact = retargeter.in_contact(mapping.scaled(walk))
    assert sum(int(c.sum()) for c in contact.values()) > 10
    assert quality.skating_frames <= 0.02


def test_a_stance_foot_keeps_its_place_but_not_its_height(humanoid, mapping, walk) -> None:
    # The stance holds the foot horizontally (skating is horizontal); its height follows its
    # target (held in all three axes, the walk's stance feet were up to 34 mm off it).
    retargeter = Retargeter(humanoid, mapping)
    robot = retargeter.run(walk)
    scaled = mapping.scaled(walk)
    targets = retargeter.targets(scaled)
    held = retargeter.in_contact(scaled)
    config = qpik.Configuration(humanoid)
    heights = []
    for frame, q in enumerate(robot.qpos):
        config.update(q)
        for task, rows in targets.items():
            if task.frame in held and held[task.frame][frame]:
                position = config.frame_pose(task.frame, "body")[:3, 3]
                heights.append(abs(position[2] - rows[frame][2, 3]))
    assert len(heights) > 10 and max(heights) < 0.02
    assert robot.metrics is not None and robot.metrics.skating_frames <= 0.02


def test_without_contacts_the_stance_feet_slide(humanoid, mapping, walk) -> None:
    loose = Retargeter(humanoid, mapping, contacts=False).run(walk).metrics
    held = Retargeter(humanoid, mapping).run(walk).metrics
    assert loose is not None and held is not None
    assert loose.skating_frames > 0.02 >= held.skating_frames


def _clip(stem: str) -> Motion:
    return qpik.retarget.load_motion(
        next(c for c in qpik.retarget.deepmimic_clips() if c.stem == stem)
    )


def test_substeps_keep_the_root_s_turning_speed_per_frame(humanoid, mapping) -> None:
    # Two steps a frame compose the root's rotations: the per-step limit is shrunk to keep the
    # frame's (kick turns the root at a 4 rad/s limit given to it).
    limit = qpik.JointVelocityLimit(humanoid)
    speeds = {humanoid.joint(j).name: 12.0 for j in range(1, humanoid.njnt)}
    root = {**speeds, "root": (1.5, 4.0)}
    robot = Retargeter(humanoid, mapping, max_velocity=root, step_time=1.0 / 60.0).run(
        _clip("humanoid3d_kick")
    )
    assert robot.metrics is not None and robot.metrics.speed_excess is not None
    assert robot.metrics.speed_excess <= 1e-9
    assert limit.max_velocity[3:6].tolist() == [4.0] * 3  # the model's own root limit
    velocity = np.empty(humanoid.nv)
    turning = []
    for before, after in zip(robot.qpos[:-1], robot.qpos[1:], strict=True):
        mujoco.mj_differentiatePos(humanoid, velocity, 1.0 / robot.fps, before, after)
        turning.append(np.abs(velocity[3:6]).max())
    assert 3.9 < max(turning) <= 4.0 + 1e-9


def test_the_free_root_moves_as_fast_as_the_motion_asks(humanoid, mapping) -> None:
    # The humanoid declares 1.5 m/s and 4 rad/s for its root; the run's pelvis goes faster. No
    # motor drives the floating base: by default only the joints' speeds are bounded, and the
    # run is followed (bounded at 1.5 m/s its keypoints trailed 0.3 m on average).
    run = _clip("humanoid3d_run")
    quality = Retargeter(humanoid, mapping).run(run).metrics
    assert quality is not None and quality.speed_excess is not None
    assert quality.speed_excess <= 1e-9
    assert quality.position_error_mean < 0.05


def test_a_clip_starting_half_a_turn_off_is_retargeted_as_well(humanoid, mapping, walk) -> None:
    retargeter = Retargeter(humanoid, mapping)
    straight = _keypoint_errors(humanoid, retargeter.run(walk), retargeter, walk)
    turned_walk = _yawed(walk, np.pi)
    turned = _keypoint_errors(humanoid, retargeter.run(turned_walk), retargeter, turned_walk)
    assert turned.mean() < straight.mean() + 0.005
    assert turned.max() < 0.15


def _followed_own_motion(model, bodies, qpos: np.ndarray) -> tuple[Retargeter, np.ndarray]:
    """The robot's own bodies over ``qpos`` ``(T, nq)`` as the source (exact targets): the
    retargeter, and each frame's mean keypoint error [m]."""
    config = qpik.Configuration(model)
    positions, orientations = [], []
    for q in qpos:
        config.update(q)
        poses = [config.frame_pose(body, "body") for body in bodies]
        positions.append([pose[:3, 3] for pose in poses])
        orientations.append([quaternion.from_matrix(pose[:3, :3]) for pose in poses])
    motion = Motion(bodies, np.array(positions), np.array(orientations), 30.0, "robot")
    entries = tuple(Entry(b, b, 10.0, 1.0, np.zeros(3), np.array([1.0, 0, 0, 0])) for b in bodies)
    mapping = Mapping("pelvis", "pelvis", 0.0, None, {}, (entries,))
    retargeter = Retargeter(model, mapping, floor_margin=0.0, contacts=False, smoothness=0.0)
    return retargeter, _keypoint_errors(model, retargeter.run(motion), retargeter, motion)


def test_a_robot_motion_as_the_source_is_followed_to_a_millimetre(humanoid) -> None:
    # Keypoints from a known trajectory of the robot's own bodies: exact targets.
    bodies = ("pelvis", "torso", "head", "left_foot", "right_foot", "left_hand", "right_hand",
              "left_shin", "right_shin", "left_forearm", "right_forearm")  # fmt: skip
    qpos = np.tile(qpik.Configuration(humanoid).q, (40, 1))
    frame = np.arange(40)
    qpos[:, 0] += 0.01 * frame
    qpos[:, 7 + 3] += 0.3 * (1 - np.cos(frame / 10))  # the left knee bends (lifting the foot)
    qpos[:, 7 + 15] += 0.4 * np.sin(frame / 8)  # a shoulder swings
    _, errors = _followed_own_motion(humanoid, bodies, qpos)
    assert errors.max() < 1e-3


def test_a_mapping_naming_a_missing_body_is_refused(humanoid) -> None:
    entries = (Entry("nowhere", "root", 1.0, 1.0, np.zeros(3), np.array([1.0, 0, 0, 0])),)
    with pytest.raises(qpik.QpikError, match="nowhere"):
        Retargeter(humanoid, Mapping("pelvis", "root", 0.0, None, {}, (entries,)))


def _mapped_positions(model, retargeter: Retargeter, qpos: np.ndarray) -> np.ndarray:
    """The world positions ``(T, B, 3)`` of the mapped bodies over ``qpos`` ``(T, nq)``."""
    bodies = [model.body(task.frame).id for task in retargeter.tasks]
    config = qpik.Configuration(model)
    positions = []
    for q in qpos:
        config.update(q)
        positions.append(config.data.xpos[bodies].copy())
    return np.array(positions)


@pytest.mark.parametrize(
    "stem",
    ["humanoid3d_cartwheel", "humanoid3d_punch", "humanoid3d_dance_b", "humanoid3d_roll"],
)
def test_a_run_started_half_a_second_later_agrees_with_the_full_run_a_second_on(
    humanoid, mapping, stem
) -> None:
    # The goal on the clips where the two runs settled apart (48 to 280 mm): every
    # mapped body within 10 mm of the full run from 1 s after the later start.
    clip = _clip(stem)
    motion = clip.slice(0, round(2 * clip.fps))
    later = round(motion.fps / 2)
    retargeter = Retargeter(humanoid, mapping)
    full = _mapped_positions(humanoid, retargeter, retargeter.run(motion).qpos)
    late = _mapped_positions(humanoid, retargeter, retargeter.run(motion.slice(later)).qpos)
    settled = round(motion.fps)
    gaps = np.linalg.norm(full[later + settled :] - late[settled:], axis=-1)
    assert gaps.size and gaps.max() < 0.01


def test_a_soft_stance_follows_the_targets_closer_and_still_holds(humanoid, mapping) -> None:
    # The stance beside the mapped tasks trades a little sliding for the targets; at the
    # default cost the contact frames still keep to the skating goal (at most 2 % too fast).
    clip = _clip("humanoid3d_walk")
    soft = Retargeter(humanoid, mapping).run(clip).metrics
    strict = Retargeter(humanoid, mapping, stance_cost=None).run(clip).metrics
    assert soft is not None and strict is not None
    assert soft.position_error_mean < strict.position_error_mean
    assert soft.skating_frames <= 0.02
    with pytest.raises(qpik.InvalidParameter, match="stance_cost"):
        Retargeter(humanoid, mapping, stance_cost=-1.0)


def test_a_hand_coming_down_fast_is_caught_by_the_floor(humanoid, tmp_path) -> None:
    # With the feet's rest-pose offset (a_r - s a_h = -12.7 mm along z) in the mapping, roll's
    # left hand comes down at some 9 m/s: from 103 mm above the floor, farther than the
    # FloorLimit's default detection distance of 0.1 m, it went 42 mm below in one step.
    text = (qpik.retarget.mapping.BUNDLED / "deepmimic_to_humanoid.toml").read_text()
    for foot in ("left_foot", "right_foot"):
        text = text.replace(
            f'{foot} = ["{foot.split("_")[0]}_ankle", 50, 5, [0.0, 0.0, 0.0]',
            f'{foot} = ["{foot.split("_")[0]}_ankle", 50, 5, [0.0, 0.0, -0.0127]',
        )
    path = tmp_path / "offset.toml"
    path.write_text(text)
    mapping = load_mapping(path)
    assert all(
        entry.position_offset[2] == -0.0127
        for entry in mapping.tables[-1]
        if entry.robot_body.endswith("_foot")
    )
    robot = Retargeter(humanoid, mapping).run(_clip("humanoid3d_roll").slice(50, 80))
    assert robot.metrics is not None and robot.metrics.floor_penetration <= 0.01
    with pytest.raises(qpik.InvalidParameter, match="floor_speed"):
        Retargeter(humanoid, mapping, floor_speed=0.0)


def test_a_hand_on_the_floor_bends_its_wrist_instead_of_lifting_the_arm(humanoid, mapping) -> None:
    # getup_facedown pushes up from the floor on its hands: the robot's hand capsule reaches
    # 0.11 m past its wrist, the source's 0.03 m. With the wrist free (the source's is fixed,
    # the mapping asks no hand orientation) the floor costs the arms little; held straight, it
    # cost the hands 8 and 19 mm and the forearms 14 and 25 mm.
    clip = _clip("humanoid3d_getup_facedown")
    floored = Retargeter(humanoid, mapping).run(clip).metrics
    free = Retargeter(humanoid, mapping, floor=False).run(clip).metrics
    assert floored is not None and free is not None
    assert floored.floor_penetration < 0.01 < free.floor_penetration
    for body in ("left_hand", "right_hand", "left_forearm", "right_forearm"):
        assert floored.keypoint_errors[body][0] < free.keypoint_errors[body][0] + 0.005


def test_a_stance_target_creeps_towards_its_source_foot_no_faster_than_its_speed() -> None:
    rng = np.random.default_rng(3)
    anchor = np.eye(4)
    anchor[:3, 3] = [0.2, -0.1, 0.05]
    targets = np.broadcast_to(np.eye(4), (30, 4, 4)).copy()
    targets[:, :3, 3] = rng.normal(0.0, 0.05, (30, 3)).cumsum(axis=0)
    rows = creep(anchor, targets, 0.01)
    path = np.concatenate([anchor[None, :2, 3], rows[:, :2, 3]])
    moves = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert moves.max() <= 0.01 + 1e-12
    gaps = np.linalg.norm(path[:-1] - targets[:, :2, 3], axis=1)
    np.testing.assert_allclose(moves, np.minimum(gaps, 0.01), atol=1e-12)  # straight at it
    np.testing.assert_array_equal(rows[:, 2, 3], anchor[2, 3])
    np.testing.assert_array_equal(rows[:, :3, :3], np.broadcast_to(np.eye(3), (30, 3, 3)))
    np.testing.assert_array_equal(creep(anchor, targets, 0.0), np.broadcast_to(anchor, rows.shape))


def test_a_creeping_stance_follows_the_source_foot_closer_and_does_not_skate(
    humanoid, mapping, walk
) -> None:
    # The walk's source feet drift while in contact; a stance held at its touchdown point
    # leaves the feet behind, one creeping at 0.1 m/s (a third of the skating speed) less so.
    held = Retargeter(humanoid, mapping, stance_speed=0.0).run(walk).metrics
    creeping = Retargeter(humanoid, mapping).run(walk).metrics
    assert held is not None and creeping is not None
    for foot in ("left_foot", "right_foot"):
        assert creeping.keypoint_errors[foot][0] < held.keypoint_errors[foot][0]
    assert creeping.skating_frames <= 0.02
    with pytest.raises(qpik.InvalidParameter, match="stance_speed"):
        Retargeter(humanoid, mapping, stance_speed=-0.1)


def test_shoulder_angles_invert_the_arm_s_rotation_on_the_branch_nearer_home(humanoid) -> None:
    # Three hinges reach each rotation as (p, r, y) and (p ± π, π − r, y ± π): near_angles
    # gives back angles of |r| < π/2 from the arm's rotation in its parent's frame, whichever
    # branch turned it.
    found = shoulders(humanoid)
    assert [(s.body, s.parent) for s in found] == [
        ("left_upper_arm", "torso"),
        ("right_upper_arm", "torso"),
    ]
    data = mujoco.MjData(humanoid)
    rng = np.random.default_rng(5)
    for shoulder in found:
        angles = rng.uniform(-1.5, 1.5, (40, 3))
        flipped = angles + np.array([np.pi, 0.0, -np.pi])
        flipped[:, 1] = np.pi - angles[:, 1]
        for turned in (angles, flipped):
            rotations = []
            for row in turned:
                data.qpos[:] = humanoid.qpos0
                data.qpos[shoulder.qpos] = row
                mujoco.mj_kinematics(humanoid, data)
                parent = data.xmat[humanoid.body(shoulder.parent).id].reshape(3, 3)
                body = data.xmat[humanoid.body(shoulder.body).id].reshape(3, 3)
                rotations.append(parent.T @ body)
            np.testing.assert_allclose(
                near_angles(shoulder, np.array(rotations)), angles, atol=1e-9
            )


def test_a_shoulder_follows_its_source_on_the_branch_nearer_home(humanoid, mapping) -> None:
    # Pulled only towards home at the posture's 0.3, spin's left shoulder went to r > π/2 and
    # sat pinned at three joint limits for most of the clip (the hand 169 mm from its targets
    # on average); pulled towards the source arm's angles on the branch nearer home it keeps
    # |r| < π/2 but for a few frames near the branches' meeting (|r| = π/2).
    spin = _clip("humanoid3d_spin")
    roll = humanoid.jnt_qposadr[humanoid.joint("left_shoulder_roll").id]
    for pull, keeps in ((0.0, False), (SHOULDER_POSTURE, True)):
        robot = Retargeter(humanoid, mapping, shoulder_posture=pull).run(spin)
        assert robot.metrics is not None
        assert (np.mean(np.abs(robot.qpos[:, roll]) > np.pi / 2) < 0.05) == keeps
        assert (robot.metrics.keypoint_errors["left_hand"][0] < 0.1) == keeps


def test_a_robot_motion_swinging_its_shoulders_is_followed_to_a_millimetre(humanoid) -> None:
    # The shoulders' pull is towards the source's own angles, not towards home: exact targets
    # of every arm body stay exact whichever hinge of a shoulder moves (a pull on the roll
    # towards home left an arm raised sideways 14 mm off its targets).
    bodies = ("pelvis", "torso", "left_upper_arm", "left_forearm", "left_hand", "right_upper_arm",
              "right_forearm", "right_hand", "left_foot", "right_foot")  # fmt: skip
    shoulder = [humanoid.jnt_qposadr[humanoid.joint(f"left_shoulder_{n}").id] for n in
                ("pitch", "roll", "yaw")]  # fmt: skip
    qpos = np.tile(qpik.Configuration(humanoid).q, (40, 1))
    swing = 1 - np.cos(np.arange(40) / 8)
    qpos[:, shoulder] += np.outer(swing, [0.3, 0.5, 0.4])  # the roll up to 1 rad
    retargeter, errors = _followed_own_motion(humanoid, bodies, qpos)
    assert len(retargeter.shoulders) == 2
    assert errors.max() < 1e-3
