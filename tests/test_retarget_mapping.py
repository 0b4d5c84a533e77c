"""qpik.retarget's mappings: GMR's ik_config JSON as it is, the same in TOML, the bundled
DeepMimic → humanoid mapping, GMR's scaling and offsets, and the errors."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import qpik
from qpik.retarget import Motion, bundled_mappings, deepmimic_clips, load_mapping, load_motion

IDENTITY = [1.0, 0.0, 0.0, 0.0]

GMR_STYLE: dict[str, Any] = {
    "robot_root_name": "pelvis",
    "human_root_name": "Hips",
    "ground_height": 0.0,
    "human_height_assumption": 1.8,
    "use_ik_match_table1": True,
    "use_ik_match_table2": True,
    "human_scale_table": {"Hips": 0.9, "LeftFoot": 0.8, "LeftHand": 0.7},
    "ik_match_table1": {
        "pelvis": ["Hips", 100, 10, [0.0, 0.0, 0.0], [0.5, -0.5, -0.5, -0.5]],
        "left_foot": ["LeftFoot", 50, 10, [0.0, 0.02, 0.0], IDENTITY],
        "left_thigh": ["LeftUpLeg", 0, 0, [0.0, 0.0, 0.0], IDENTITY],
    },
    "ik_match_table2": {
        "pelvis": ["Hips", 100, 5, [0.0, 0.0, 0.0], [0.5, -0.5, -0.5, -0.5]],
        "left_hand": ["LeftHand", 10, 5, [0.0, 0.0, 0.0], IDENTITY],
    },
}


def as_toml(data: dict[str, Any]) -> str:
    """The same keys in TOML (strings, numbers, booleans, arrays and one level of tables)."""

    def value(item: Any) -> str:
        if isinstance(item, bool):
            return "true" if item else "false"
        if isinstance(item, (list, tuple)):
            return "[" + ", ".join(value(part) for part in item) + "]"
        return json.dumps(item)

    lines = [f"{key} = {value(item)}" for key, item in data.items() if not isinstance(item, dict)]
    for key, table in data.items():
        if isinstance(table, dict):
            lines += [f"[{key}]"] + [f"{name} = {value(item)}" for name, item in table.items()]
    return "\n".join(lines) + "\n"


def write(tmp_path: Path, data: dict[str, Any], suffix: str = ".json") -> Path:
    path = tmp_path / f"mapping{suffix}"
    path.write_text(json.dumps(data) if suffix == ".json" else as_toml(data))
    return path


def test_a_gmr_ik_config_reads_as_it_is_and_the_same_in_toml(tmp_path: Path) -> None:
    mapping = load_mapping(write(tmp_path, GMR_STYLE))
    assert (mapping.robot_root, mapping.human_root) == ("pelvis", "Hips")
    assert mapping.human_height == 1.8 and mapping.ground_height == 0.0
    assert mapping.scale == {"Hips": 0.9, "LeftFoot": 0.8, "LeftHand": 0.7}
    stage1, stage2 = mapping.tables
    # GMR makes no task of an entry whose weights are both 0
    assert [entry.robot_body for entry in stage1] == ["pelvis", "left_foot"]
    assert [entry.human_body for entry in stage2] == ["Hips", "LeftHand"]
    foot = stage1[1]
    assert (foot.position_weight, foot.rotation_weight) == (50.0, 10.0)
    np.testing.assert_array_equal(foot.position_offset, [0.0, 0.02, 0.0])
    np.testing.assert_array_equal(stage1[0].rotation_offset, [0.5, -0.5, -0.5, -0.5])
    toml = load_mapping(write(tmp_path, GMR_STYLE, ".toml"))
    assert toml.scale == mapping.scale and toml.human_height == mapping.human_height
    for ours, theirs in zip(toml.tables, mapping.tables, strict=True):
        for a, b in zip(ours, theirs, strict=True):
            assert a.robot_body == b.robot_body and a.human_body == b.human_body
            np.testing.assert_array_equal(a.rotation_offset, b.rotation_offset)


def test_a_stage_switched_off_is_left_out(tmp_path: Path) -> None:
    mapping = load_mapping(write(tmp_path, {**GMR_STYLE, "use_ik_match_table1": False}))
    assert len(mapping.tables) == 1 and mapping.tables[0][1].robot_body == "left_hand"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"ik_match_table3": {}}, "unknown keys ik_match_table3; the keys are: robot_root_name"),
        ({"robot_root_name": None}, "robot_root_name must be a body name"),
        ({"human_scale_table": {"Hips": -1}}, "human_scale_table['Hips'] must be positive"),
        ({"ik_match_table1": {"pelvis": ["Hips", 1, 1]}}, "ik_match_table1['pelvis'] must be"),
        (
            {"ik_match_table1": {"pelvis": ["Hips", 1, 1, [0, 0], IDENTITY]}},
            "position offset must be 3 numbers",
        ),
        (
            {"ik_match_table1": {"pelvis": ["Hips", 1, 1, [0, 0, 0], [0, 0, 0, 0]]}},
            "rotation offset is a zero quaternion",
        ),
        ({"ik_match_table1": {"pelvis": ["Hips", -1, 1, [0, 0, 0], IDENTITY]}}, "must be >= 0"),
        ({"ground_height": float("nan")}, "ground_height must be a finite number"),
    ],
)
def test_a_bad_mapping_names_the_file_and_the_fault(
    tmp_path: Path, change: dict[str, Any], message: str
) -> None:
    path = write(tmp_path, {**GMR_STYLE, **change})
    with pytest.raises(qpik.InvalidMapping, match=re.escape(str(path))) as error:
        load_mapping(path)
    assert message in str(error.value)


def test_missing_keys_broken_files_and_unknown_names_are_reported(tmp_path: Path) -> None:
    data = {key: value for key, value in GMR_STYLE.items() if key != "human_root_name"}
    with pytest.raises(qpik.InvalidMapping, match="missing human_root_name"):
        load_mapping(write(tmp_path, data))
    broken = tmp_path / "broken.toml"
    broken.write_text("robot_root_name = ")
    with pytest.raises(qpik.InvalidMapping, match="not valid toml"):
        load_mapping(broken)
    with pytest.raises(qpik.InvalidMapping, match="the bundled ones are: deepmimic_to_humanoid"):
        load_mapping("no_such_mapping")


def test_a_robot_body_the_model_lacks_is_named_with_the_bodies_it_has(tmp_path: Path) -> None:
    model = qpik.load_robot("humanoid")
    with pytest.raises(qpik.InvalidMapping, match=r"no body 'base_link'; its bodies are: .*head"):
        load_mapping(write(tmp_path, {**GMR_STYLE, "robot_root_name": "base_link"}), model=model)
    assert load_mapping(write(tmp_path, GMR_STYLE), model=model).robot_root == "pelvis"
    with pytest.raises(
        qpik.InvalidMapping, match="the robot has no body 'pelvis', 'left_foot', 'left_hand'"
    ):
        load_mapping(write(tmp_path, GMR_STYLE), model=qpik.load_robot("panda"))


def toy_motion(frames: int = 3) -> Motion:
    """Hips at (1, 2, 3) + t, a foot 1 m in front of them, a hand turned 90° about z."""
    base = np.array([1.0, 2.0, 3.0]) + np.arange(frames)[:, None]
    positions = np.stack([base, base + np.array([1.0, 0, 0]), base + np.array([0, 0, 1.0])], 1)
    turn = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]
    orientations = np.tile([IDENTITY, IDENTITY, turn], (frames, 1, 1))
    return Motion(("Hips", "LeftFoot", "LeftHand"), positions, orientations, 30.0, "toy")


def test_scaled_is_gmr_s_scaling_about_the_root_and_the_ground_shift(tmp_path: Path) -> None:
    mapping = load_mapping(write(tmp_path, {**GMR_STYLE, "ground_height": 0.25}))
    motion = toy_motion()
    scaled = mapping.scaled(motion)
    root = motion.positions[:, 0]
    # p_r' = s_r p_r − g e_z and p_b' = s_b (p_b − p_r) + s_r p_r − g e_z
    ground = np.array([0.0, 0.0, 0.25])
    np.testing.assert_allclose(scaled.positions[:, 0], 0.9 * root - ground)
    np.testing.assert_allclose(scaled.positions[:, 1], np.array([0.8, 0, 0]) + 0.9 * root - ground)
    np.testing.assert_allclose(scaled.positions[:, 2], np.array([0, 0, 0.7]) + 0.9 * root - ground)
    np.testing.assert_array_equal(scaled.orientations, motion.orientations)
    taller = mapping.scaled(motion, height=2.7)  # 1.5 × the 1.8 m the scales assume
    np.testing.assert_allclose(taller.positions[:, 1] - taller.positions[:, 0], [[1.2, 0, 0]] * 3)


def test_targets_offset_each_body_in_its_own_turned_frame(tmp_path: Path) -> None:
    data = {
        **GMR_STYLE,
        "ik_match_table2": {"left_hand": ["LeftHand", 1, 1, [0.1, 0.0, 0.0], IDENTITY]},
    }
    mapping = load_mapping(write(tmp_path, data))
    motion = toy_motion()
    positions, orientations = mapping.targets(motion, stage=1)
    # the hand is turned 90° about z, so its local x offset points along world y
    np.testing.assert_allclose(positions[:, 0], motion.positions[:, 2] + [0, 0.1, 0], atol=1e-12)
    np.testing.assert_allclose(orientations[:, 0], motion.orientations[:, 2], atol=1e-12)
    pelvis, turned = mapping.targets(motion, stage=0)
    # the rotation offset is applied on the right: q_b ⊗ r
    np.testing.assert_allclose(turned[:, 0], np.tile([0.5, -0.5, -0.5, -0.5], (3, 1)))
    np.testing.assert_allclose(pelvis[:, 0], motion.positions[:, 0])


def test_a_motion_lacking_a_human_body_is_named(tmp_path: Path) -> None:
    mapping = load_mapping(write(tmp_path, GMR_STYLE))
    motion = toy_motion()
    part = Motion(motion.names[:2], motion.positions[:, :2], motion.orientations[:, :2], 30.0)
    with pytest.raises(qpik.InvalidMapping, match="no keypoint 'LeftHand'"):
        mapping.scaled(part)


def test_the_bundled_deepmimic_mapping_fits_the_humanoid_and_the_clips() -> None:
    pytest.importorskip("pybullet_data")
    assert "deepmimic_to_humanoid" in bundled_mappings()
    model = qpik.load_robot("humanoid")
    mapping = load_mapping("deepmimic_to_humanoid", model=model)
    assert len(mapping.tables) == 2 and len(mapping.robot_bodies) == model.nbody - 1
    walk = next(path for path in deepmimic_clips() if path.name == "humanoid3d_walk.txt")
    scaled = mapping.scaled(load_motion(walk))
    # scaled to the robot: the pelvis near the humanoid's standing height, a sole on the floor
    home = model.key("home").qpos
    np.testing.assert_allclose(scaled.positions[:, 0, 2], home[2], atol=0.03)
    feet = [scaled.index("left_ankle"), scaled.index("right_ankle")]
    assert np.all(np.abs(scaled.positions[:, feet, 2].min(axis=1) - 0.04) < 0.03)


def test_the_bundled_mapping_asks_no_orientation_of_a_source_body_on_a_fixed_joint() -> None:
    # DeepMimic's wrists are fixed joints: their orientation is the forearm's, which has its own
    # target. Asked of the robot's hand, it held the robot's wrist straight.
    pytest.importorskip("pybullet_data")
    kinds = qpik.retarget.deepmimic.humanoid_skeleton().kinds
    mapping = load_mapping("deepmimic_to_humanoid")
    fixed = {name for name, kind in kinds.items() if kind == "fixed"}
    entries = [e for table in mapping.tables for e in table if e.human_body in fixed]
    assert {e.robot_body for e in entries} == {"left_hand", "right_hand"}
    assert all(e.rotation_weight == 0.0 and e.position_weight > 0.0 for e in entries)
