"""Configuration: start, update, integrate, frame poses and Jacobians against finite differences."""

from __future__ import annotations

import warnings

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
    with pytest.raises(qpik.InvalidFrame, match=r"its bodies are: .*'link7'"):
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


def test_a_start_outside_the_joint_ranges_warns_once_naming_the_joints(
    panda: mujoco.MjModel,
) -> None:
    q = qpik.Configuration(panda).q
    q[3] = panda.jnt_range[3, 1] + 0.2  # joint4, above its range
    q[5] = panda.jnt_range[5, 0] - 0.1  # joint6, below
    with pytest.warns(qpik.OutsideJointRange, match="2 joints: joint4 = .*; joint6 = ") as caught:
        config = qpik.Configuration(panda, q)
    assert len(caught) == 1
    assert f"range [{panda.jnt_range[3, 0]:.4g}, {panda.jnt_range[3, 1]:.4g}]" in str(
        caught[0].message
    )
    assert caught[0].filename == __file__, "the warning points at the caller's line"
    task = qpik.PoseTask("ee", "site")
    task.set_target(config.frame_pose("ee", "site"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        config.update(q)  # update, called every step of a loop, never checks
        qpik.solve(config, [task], max_iters=1)  # the same q: warned already
    config.update(qpik.Configuration(panda).q)
    q[5] = panda.jnt_range[5, 0]  # at a bound is inside
    config.update(q)
    with pytest.warns(qpik.OutsideJointRange, match="1 joint: joint4") as caught:
        qpik.solve(config, [task], max_iters=1)
    assert caught[0].filename == __file__
    assert issubclass(qpik.OutsideJointRange, qpik.QpikWarning)


def test_a_start_inside_the_ranges_does_not_warn(panda: mujoco.MjModel) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        config = qpik.Configuration(panda)
        config.update(panda.jnt_range[:, 1] + 1e-12)  # rounding past a bound is not outside
        qpik.Configuration(panda, config.q)
