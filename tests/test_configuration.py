"""Configuration: start, update, integrate, frame poses and Jacobians against finite differences."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import ROBOTS, random_q

import qpik
from qpik import se3


def test_starts_at_home_keyframe_or_qpos0(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    np.testing.assert_array_equal(config.q, panda.key("home").qpos)
    bare = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='j' ref='0.3'/><geom size='.1'/></body>"
        "</worldbody></mujoco>"
    )
    np.testing.assert_array_equal(qpik.Configuration(bare).q, bare.qpos0)


def test_q_is_a_copy_and_update_runs_kinematics(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    q = config.q
    q[0] = 1.0
    assert config.q[0] == 0.0
    config.update(q)
    data = mujoco.MjData(panda)
    data.qpos[:] = q
    mujoco.mj_kinematics(panda, data)
    pose = config.frame_pose("ee", "site")
    np.testing.assert_allclose(pose[:3, 3], data.site("ee").xpos)
    np.testing.assert_allclose(pose[:3, :3], data.site("ee").xmat.reshape(3, 3))
    np.testing.assert_array_equal(pose[3], [0, 0, 0, 1])


def test_integrate_matches_mj_integrate_pos(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    dq = np.linspace(-0.1, 0.1, panda.nv)
    expected = config.q
    mujoco.mj_integratePos(panda, expected, dq, 1.0)
    config.integrate(dq)
    np.testing.assert_allclose(config.q, expected)


def test_unknown_frame_lists_the_frames_of_that_kind(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    with pytest.raises(qpik.InvalidFrame, match="'ee'") as info:
        config.frame_pose("end_effector", "site")
    assert "no site named 'end_effector'" in str(info.value)
    with pytest.raises(qpik.InvalidFrame, match="'link7'"):
        config.frame_jacobian("link99", "body")
    with pytest.raises(qpik.InvalidParameter, match="body"):
        config.frame_pose("ee", "joint")  # type: ignore[arg-type]


def _displaced(model: mujoco.MjModel, q: np.ndarray, v: np.ndarray, eps: float) -> np.ndarray:
    moved = q.copy()
    mujoco.mj_integratePos(model, moved, v, eps)
    return moved


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize(("kind", "frame"), [("site", "ee"), ("body", None), ("geom", None)])
def test_frame_jacobian_matches_finite_differences(name: str, kind: str, frame: str | None) -> None:
    model = qpik.load_robot(name)
    rng = np.random.default_rng(0)
    config = qpik.Configuration(model)
    last = {"site": model.nsite, "body": model.nbody, "geom": model.ngeom}[kind] - 1
    frame = frame or mujoco.mj_id2name(model, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), last)
    eps = 1e-6
    for _ in range(5):
        q = random_q(model, rng)
        v = rng.normal(size=model.nv)
        config.update(q)
        jacobian = config.frame_jacobian(frame, kind)  # type: ignore[arg-type]
        config.update(_displaced(model, q, v, eps))
        plus = config.frame_pose(frame, kind)  # type: ignore[arg-type]
        config.update(_displaced(model, q, v, -eps))
        minus = config.frame_pose(frame, kind)  # type: ignore[arg-type]
        linear = (plus[:3, 3] - minus[:3, 3]) / (2 * eps)
        angular = se3.log_rotation(plus[:3, :3] @ minus[:3, :3].T) / (2 * eps)
        np.testing.assert_allclose(jacobian[:3] @ v, linear, atol=1e-7)
        np.testing.assert_allclose(jacobian[3:] @ v, angular, atol=1e-7)
