"""contact_ground: the mapping's ground that stands the robot's soles where the source's feet
touch the floor."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import qpik
from qpik.retarget import (
    Motion,
    contact_ground,
    deepmimic_clips,
    load_mapping,
    load_motion,
    quaternion,
)
from qpik.retarget.mapping import Entry, Mapping
from qpik.retarget.metrics import geom_lowest_points

BODIES = ("pelvis", "left_foot", "right_foot")


def _standing(model, frames: int = 20, lift: float = 0.0) -> Motion:
    """The robot's own bodies, standing at home while the pelvis sways, ``lift`` [m] up."""
    config = qpik.Configuration(model)
    positions, orientations = [], []
    for frame in range(frames):
        q = config.q
        q[7 + 15] = 0.3 * np.sin(frame / 5)  # a shoulder swings; the feet stay put
        config.update(q)
        poses = [config.frame_pose(body, "body") for body in BODIES]
        positions.append([pose[:3, 3] + [0.0, 0.0, lift] for pose in poses])
        orientations.append([quaternion.from_matrix(pose[:3, :3]) for pose in poses])
    return Motion(BODIES, np.array(positions), np.array(orientations), 30.0, "standing")


def _identity(ground: float = 0.0) -> Mapping:
    entries = tuple(Entry(b, b, 10.0, 1.0, np.zeros(3), np.array([1.0, 0, 0, 0])) for b in BODIES)
    return Mapping("pelvis", "pelvis", ground, None, {}, (entries,))


def test_the_robot_s_own_stance_gives_its_soles_height() -> None:
    humanoid = qpik.load_robot("humanoid")
    config = qpik.Configuration(humanoid)
    soles = [humanoid.geom(foot).id for foot in ("left_foot", "right_foot")]
    sole = geom_lowest_points(humanoid, config.data)[soles].min()
    for ground in (0.0, 0.02):  # the mapping's own ground shifts the soles it measures
        found = contact_ground(humanoid, _identity(ground), [_standing(humanoid)])
        assert found == pytest.approx(sole, abs=1e-9)
    lifted = contact_ground(humanoid, _identity(), [_standing(humanoid, lift=0.05)])
    assert lifted == pytest.approx(sole + 0.05, abs=1e-9)


def test_a_source_that_never_touches_the_floor_is_refused() -> None:
    humanoid = qpik.load_robot("humanoid")
    with pytest.raises(qpik.InvalidParameter, match="no foot contact"):
        contact_ground(humanoid, _identity(), [_standing(humanoid, lift=0.5)])


def test_the_bundled_mapping_s_ground_is_its_clips_contact_ground() -> None:
    pytest.importorskip("pybullet_data", reason="the DeepMimic clips come with pybullet")
    humanoid = qpik.load_robot("humanoid")
    mapping = load_mapping("deepmimic_to_humanoid")
    clips = [load_motion(clip) for clip in deepmimic_clips()]
    found = contact_ground(humanoid, dataclasses.replace(mapping, ground_height=0.0), clips)
    assert mapping.ground_height == pytest.approx(found, abs=1e-4)
