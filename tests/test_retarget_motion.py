"""qpik.retarget's motions: the DeepMimic, BVH and keypoint loaders, resampling, bad files."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import qpik
from qpik.retarget import Motion, deepmimic_clips, load_motion, quaternion
from qpik.retarget.deepmimic import JOINT_ORDER, humanoid_skeleton
from qpik.retarget.skeleton import Y_UP_TO_Z_UP

pytest.importorskip("pybullet_data")


def walk_path() -> Path:
    return next(path for path in deepmimic_clips() if path.name == "humanoid3d_walk.txt")


def bone_lengths(motion: Motion) -> np.ndarray:
    """``(T, K − 1)`` distances from each link to its parent."""
    parents = list(humanoid_skeleton().skeleton.parents[1:])
    return np.linalg.norm(motion.positions[:, 1:] - motion.positions[:, parents], axis=-1)


@pytest.mark.parametrize("path", deepmimic_clips(), ids=lambda path: path.name)
def test_every_deepmimic_clip_loads_on_a_rigid_skeleton(path: Path) -> None:
    motion = load_motion(path)
    assert motion.frames > 10 and 10 < motion.fps < 100
    assert motion.names == humanoid_skeleton().skeleton.names
    lengths = bone_lengths(motion)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(motion.orientations, axis=-1), 1.0, atol=1e-12)
    # the orientations carry the positions: p_child = p_parent + R_parent C offset_child
    skeleton = humanoid_skeleton().skeleton
    parents = list(skeleton.parents[1:])
    rotations = quaternion.to_matrix(motion.orientations[:, parents])
    bones = np.einsum("tkij,kj->tki", rotations, skeleton.offsets[1:] @ Y_UP_TO_Z_UP.T)
    np.testing.assert_allclose(
        motion.positions[:, 1:], motion.positions[:, parents] + bones, atol=1e-12
    )


def test_the_bundled_clips_are_the_twenty_humanoid_ones() -> None:
    clips = deepmimic_clips()
    assert len(clips) == 20 and all(path.is_file() for path in clips)


def test_a_walk_stands_on_the_ground_z_up_facing_x() -> None:
    motion = load_motion(walk_path())
    feet = motion.positions[:, [motion.index("left_ankle"), motion.index("right_ankle")], 2]
    # the ankle sits 5 cm above the sole of the URDF's foot box: one foot is down in every frame
    assert np.all((feet.min(axis=1) > 0.02) & (feet.min(axis=1) < 0.12))
    root = motion.positions[:, 0]
    assert np.all((root[:, 2] > 0.75) & (root[:, 2] < 0.95))  # the URDF at 1/4 of its scale
    assert root[-1, 0] - root[0, 0] > 0.8  # forward is +x
    left, right = motion.index("left_hip"), motion.index("right_hip")
    assert np.all(motion.positions[:, left, 1] > motion.positions[:, right, 1])  # left is +y
    assert np.all(motion.positions[:, motion.index("neck"), 2] > root[:, 2] + 0.4)


def test_a_frame_held_twice_as_long_is_resampled_onto_the_clip_rate(tmp_path: Path) -> None:
    data = json.loads(walk_path().read_text())
    step = data["Frames"][0][0]
    data["Frames"][4][0] = 2 * step
    path = tmp_path / "held.txt"
    path.write_text(json.dumps(data))
    motion = load_motion(path)
    assert motion.frames == len(data["Frames"]) + 1
    assert motion.fps == pytest.approx(1 / step)
    lengths = bone_lengths(motion)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=1e-9)


def broken_clip(tmp_path: Path, edit: str) -> Path:
    text = walk_path().read_text()
    data = json.loads(text)
    if edit == "truncated":
        out = text[: len(text) // 2]
    else:
        if edit == "nan":
            data["Frames"][3][8] = float("nan")  # the chest quaternion's w
        elif edit == "zero":
            data["Frames"][3][8:12] = [0.0, 0.0, 0.0, 0.0]
        elif edit == "short":
            data["Frames"][5] = data["Frames"][5][:-5]
        elif edit == "frames":
            data = {"Loop": "wrap"}
        out = json.dumps(data)
    path = tmp_path / f"{edit}.txt"
    path.write_text(out)
    return path


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("truncated", "not valid JSON"),
        ("nan", "frame 3: 'chest' holds a non-finite value"),
        ("zero", "quaternion of 'chest' at frame 3 is zero"),
        ("short", "frame 5 has 39 values, a DeepMimic humanoid frame has 44"),
        ("frames", "'Frames' is a non-empty list"),
    ],
)
def test_a_bad_deepmimic_clip_names_the_file_and_the_fault(
    tmp_path: Path, edit: str, message: str
) -> None:
    path = broken_clip(tmp_path, edit)
    with pytest.raises(qpik.InvalidMotion, match=re.escape(str(path))) as error:
        load_motion(path)
    assert message in str(error.value)


def test_a_short_frame_names_the_joint_it_lacks(tmp_path: Path) -> None:
    with pytest.raises(qpik.InvalidMotion, match="'left_shoulder'"):
        load_motion(broken_clip(tmp_path, "short"))


def test_resampling_keeps_the_source_frames_and_interpolates_between() -> None:
    motion = load_motion(walk_path())
    double = motion.resample(2 * motion.fps)
    assert double.frames == 2 * motion.frames - 1
    np.testing.assert_allclose(double.positions[::2], motion.positions, atol=1e-12)
    np.testing.assert_allclose(
        np.abs(np.sum(double.orientations[::2] * motion.orientations, axis=-1)), 1.0, atol=1e-12
    )
    midpoint = 0.5 * (motion.positions[:-1] + motion.positions[1:])
    np.testing.assert_allclose(double.positions[1::2], midpoint, atol=1e-12)
    # a slerp midpoint is equally far (in angle) from both ends
    near = np.abs(np.sum(double.orientations[1::2] * motion.orientations[:-1], axis=-1))
    far = np.abs(np.sum(double.orientations[1::2] * motion.orientations[1:], axis=-1))
    np.testing.assert_allclose(near, far, atol=1e-9)
    half = motion.resample(motion.fps / 2)
    np.testing.assert_allclose(half.positions, motion.positions[::2], atol=1e-12)
    assert half.duration <= motion.duration


def test_slice_takes_python_ranges_and_rejects_an_empty_one() -> None:
    motion = load_motion(walk_path())
    part = motion.slice(5, 15)
    assert part.frames == 10
    np.testing.assert_array_equal(part.positions, motion.positions[5:15])
    assert motion.slice(-3).frames == 3
    with pytest.raises(qpik.InvalidParameter, match="holds no frame"):
        motion.slice(10, 10)


def test_a_motion_is_read_only_and_checked() -> None:
    motion = load_motion(walk_path())
    with pytest.raises(ValueError):
        motion.positions[0, 0, 0] = 1.0
    with pytest.raises(qpik.InvalidMotion, match="shape"):
        Motion(("a", "b"), np.zeros((3, 1, 3)), np.zeros((3, 1, 4)), 30.0)
    with pytest.raises(qpik.InvalidMotion, match="norm"):
        Motion(("a",), np.zeros((3, 1, 3)), np.full((3, 1, 4), 0.9), 30.0)
    with pytest.raises(qpik.InvalidMotion, match="fps"):
        Motion(("a",), np.zeros((1, 1, 3)), np.array([[[1.0, 0, 0, 0]]]), 0.0)


LEG_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Knee
  {
    OFFSET 0 -40 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -40 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
0 90 0 0 0 0 0 0 0
10 90 0 0 0 90 90 90 0
"""


def test_a_bvh_file_gives_its_forward_kinematics_in_z_up_metres(tmp_path: Path) -> None:
    path = tmp_path / "leg.bvh"
    path.write_text(LEG_BVH)
    motion = load_motion(path)
    assert motion.names == ("Hips", "Knee", "Knee_end") and motion.fps == pytest.approx(25)
    # frame 0 stands straight: (0, 90, 0), (0, 50, 0), (0, 10, 0) cm, Y-up
    np.testing.assert_allclose(motion.positions[0], [[0, 0, 0.9], [0, 0, 0.5], [0, 0, 0.1]])
    # frame 1: the hips yaw 90° about Y-up's y, the knee turns Rz(90°) Rx(90°) in that order,
    # so its bone (0, -40, 0) becomes (0, 0, -40) and then (-40, 0, 0) in the world
    np.testing.assert_allclose(
        motion.positions[1], [[0.1, 0, 0.9], [0.1, 0, 0.5], [-0.3, 0, 0.5]], atol=1e-12
    )
    yaw = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])  # 90° about z, Z-up
    np.testing.assert_allclose(motion.orientations[1, 0], yaw, atol=1e-12)
    z_up = load_motion(path, up="z", scale=1.0)
    np.testing.assert_allclose(z_up.positions[0, 1], [0, 50, 0])


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda text: text.rsplit("\n", 2)[0] + "\n", "'Frames: 2' but the file holds 1 frames"),
        (lambda text: text.replace("10 90 0 0", "10 nan 0 0"), "frame 1 holds a non-finite"),
        (lambda text: text.replace("10 90 0 0 0", "10 90 0 0"), "other than 9 numbers"),
        (lambda text: text.split("MOTION")[0], "no MOTION section"),
        (lambda text: text.replace("Zrotation X", "Wrotation X"), "has channels"),
        (lambda text: text.replace("  }\n}\nMOTION", "}\nMOTION"), "braces do not balance"),
    ],
)
def test_a_bad_bvh_file_names_the_file_and_the_fault(
    tmp_path: Path, edit: object, message: str
) -> None:
    path = tmp_path / "bad.bvh"
    path.write_text(edit(LEG_BVH))  # type: ignore[operator]
    with pytest.raises(qpik.InvalidMotion, match=re.escape(str(path))) as error:
        load_motion(path)
    assert message in str(error.value)


def test_a_keypoint_archive_round_trips(tmp_path: Path) -> None:
    motion = load_motion(walk_path())
    saved = motion.save(tmp_path / "walk.npz")
    again = load_motion(saved)
    assert again.names == motion.names and again.fps == motion.fps and again.oriented
    np.testing.assert_array_equal(again.positions, motion.positions)
    np.testing.assert_allclose(again.orientations, motion.orientations, rtol=0, atol=1e-15)
    np.savez(tmp_path / "points.npz", names=["a"], positions=np.ones((4, 1, 3)), fps=50.0)
    points = load_motion(tmp_path / "points.npz")
    assert not points.oriented and points.frames == 4
    np.testing.assert_array_equal(points.orientations, np.tile([1.0, 0, 0, 0], (4, 1, 1)))


@pytest.mark.parametrize(
    ("arrays", "message"),
    [
        ({"names": ["a", "b"], "positions": np.zeros((4, 1, 3)), "fps": 30.0}, "(T, 2, 3)"),
        ({"names": ["a"], "positions": np.zeros((4, 1, 3))}, "lacks fps"),
        (
            {
                "names": ["a"],
                "positions": np.zeros((2, 1, 3)),
                "orientations": np.array([[[1.0, 0, 0, 0]], [[np.nan, 0, 0, 0]]]),
                "fps": 30.0,
            },
            "the quaternion of 'a' at frame 1 is not finite",
        ),
        (
            {"names": ["a"], "positions": np.zeros((2, 1, 3)), "velocity": 1, "fps": 3},
            "unknown arrays velocity",
        ),
    ],
)
def test_a_bad_keypoint_archive_names_the_file_and_the_fault(
    tmp_path: Path, arrays: dict[str, object], message: str
) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)  # type: ignore[arg-type]
    with pytest.raises(qpik.InvalidMotion, match=re.escape(str(path))) as error:
        load_motion(path)
    assert message in str(error.value)


def test_load_motion_needs_a_known_format_and_an_existing_file(tmp_path: Path) -> None:
    with pytest.raises(qpik.InvalidParameter, match="format='deepmimic', 'bvh' or 'npz'"):
        load_motion(tmp_path / "clip.fbx")
    with pytest.raises(qpik.InvalidMotion, match="no such motion file"):
        load_motion(tmp_path / "missing.bvh")
    with pytest.raises(qpik.InvalidParameter, match="BVH files only"):
        load_motion(walk_path(), scale=0.01)


def test_a_lafan1_style_file_translates_each_joint_by_its_position_channels(
    tmp_path: Path,
) -> None:
    """LAFAN1 gives every joint position channels (equal to its offset); a joint translated by
    them moves its subtree."""
    six = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
    text = LEG_BVH.replace("    CHANNELS 3 Zrotation Xrotation Yrotation", f"    {six}")
    text = text.replace("0 90 0 0 0 0 0 0 0\n", "0 90 0 0 0 0 0 -40 0 0 0 0\n")
    text = text.replace("10 90 0 0 0 90 90 90 0\n", "10 90 0 0 0 0 0 -30 0 0 0 0\n")
    path = tmp_path / "lafan.bvh"
    path.write_text(text)
    motion = load_motion(path)
    np.testing.assert_allclose(motion.positions[0], [[0, 0, 0.9], [0, 0, 0.5], [0, 0, 0.1]])
    np.testing.assert_allclose(
        motion.positions[1], [[0.1, 0, 0.9], [0.1, 0, 0.6], [0.1, 0, 0.2]], atol=1e-12
    )


def test_quaternions_match_their_matrices_and_slerp_turns_evenly() -> None:
    rng = np.random.default_rng(7)
    q = rng.normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    p = rng.normal(size=(200, 4))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    back = quaternion.from_matrix(quaternion.to_matrix(q))
    np.testing.assert_allclose(back, q * np.sign(q[:, :1]), atol=1e-12)
    np.testing.assert_allclose(
        quaternion.to_matrix(quaternion.multiply(q, p)),
        quaternion.to_matrix(q) @ quaternion.to_matrix(p),
        atol=1e-12,
    )
    for t in (0.0, 0.25, 1.0):
        between = quaternion.slerp(q, p, np.full(200, t))
        # the angle from q grows linearly in t (on the shorter arc)
        whole = 2 * np.arccos(np.clip(np.abs(np.sum(q * p, axis=1)), 0, 1))
        part = 2 * np.arccos(np.clip(np.abs(np.sum(q * between, axis=1)), 0, 1))
        np.testing.assert_allclose(part, t * whole, atol=1e-6)


def test_deepmimic_forward_kinematics_agrees_with_pybullet_s_own() -> None:
    """pybullet poses the URDF at 1/4 scale from a clip's frame: the same link frames, Y-up
    (to its single precision)."""
    pybullet = pytest.importorskip("pybullet")
    import pybullet_data

    path = next(path for path in deepmimic_clips() if path.name == "humanoid3d_spinkick.txt")
    frames = json.loads(path.read_text())["Frames"]
    motion = load_motion(path)
    kinds = humanoid_skeleton().kinds
    client = pybullet.connect(pybullet.DIRECT)
    try:
        urdf = str(Path(pybullet_data.getDataPath()) / "humanoid" / "humanoid.urdf")
        body = pybullet.loadURDF(urdf, globalScaling=0.25, physicsClientId=client)
        joints = {
            pybullet.getJointInfo(body, j, physicsClientId=client)[1].decode(): j
            for j in range(pybullet.getNumJoints(body, physicsClientId=client))
        }
        for t in (0, 20, 50):
            frame = frames[t]
            xyzw = [frame[5], frame[6], frame[7], frame[4]]
            pybullet.resetBasePositionAndOrientation(body, frame[1:4], xyzw, physicsClientId=client)
            column = 8
            for name in JOINT_ORDER:
                if kinds[name] == "spherical":
                    w, x, y, z = np.array(frame[column : column + 4]) / np.linalg.norm(
                        frame[column : column + 4]
                    )
                    pybullet.resetJointStateMultiDof(
                        body, joints[name], [x, y, z, w], physicsClientId=client
                    )
                    column += 4
                else:
                    pybullet.resetJointState(
                        body, joints[name], frame[column], physicsClientId=client
                    )
                    column += 1
            for k, name in enumerate(motion.names[1:], start=1):
                state = pybullet.getLinkState(
                    body, joints[name], computeForwardKinematics=True, physicsClientId=client
                )
                position, (x, y, z, w) = np.array(state[4]), state[5]
                rotation = quaternion.to_matrix(np.array([w, x, y, z]))
                np.testing.assert_allclose(
                    motion.positions[t, k], Y_UP_TO_Z_UP @ position, atol=1e-5
                )
                np.testing.assert_allclose(
                    quaternion.to_matrix(motion.orientations[t, k]),
                    Y_UP_TO_Z_UP @ rotation @ Y_UP_TO_Z_UP.T,
                    atol=1e-5,
                )
    finally:
        pybullet.disconnect(client)
