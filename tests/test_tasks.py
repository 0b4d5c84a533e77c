"""Tasks: their Jacobians are the derivatives of their errors; costs, gains and targets checked."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import ROBOTS, finite_difference, random_q

import qpik

FRAMES = {
    "panda": [("ee", "site"), ("link6", "body"), ("hand", "geom")],
    "ur5e": [("ee", "site"), ("wrist_2_link", "body"), ("wrist_3", "geom")],
    "planar_2link": [("ee", "site"), ("link2", "body"), ("link2", "geom")],
}


@pytest.mark.parametrize("name", ROBOTS)
def test_pose_task_jacobian_matches_finite_differences(name: str) -> None:
    model = qpik.load_robot(name)
    rng = np.random.default_rng(1)
    config = qpik.Configuration(model)
    for frame, kind in FRAMES[name]:
        task = qpik.PoseTask(frame, kind)  # type: ignore[arg-type]
        for _ in range(5):
            config.update(random_q(model, rng))
            task.set_target(config.frame_pose(frame, kind))  # type: ignore[arg-type]
            config.update(random_q(model, rng))
            v = rng.normal(size=model.nv)
            np.testing.assert_allclose(
                task.jacobian(config) @ v, finite_difference(task, config, v), atol=2e-6
            )


def test_posture_task_jacobian_matches_finite_differences(robot: str) -> None:
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(2)
    task = qpik.PostureTask(model)
    task.set_target(random_q(model, rng))
    config = qpik.Configuration(model, random_q(model, rng))
    v = rng.normal(size=model.nv)
    np.testing.assert_allclose(
        task.jacobian(config) @ v, finite_difference(task, config, v), atol=1e-8
    )


def test_pose_error_is_desired_minus_current(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    target = config.frame_pose("ee", "site")
    target[:3, 3] += [0.1, -0.2, 0.05]
    task = qpik.PoseTask("ee", "site")
    task.set_target(target)
    np.testing.assert_allclose(task.error(config), [0.1, -0.2, 0.05, 0, 0, 0], atol=1e-12)


def test_zero_orientation_cost_drops_the_orientation_rows(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee", "site", position_cost=[1.0, 2.0, 3.0], orientation_cost=0.0)
    task.set_target(np.eye(4))
    residual = task.residual(config)
    assert residual.jacobian.shape == (3, panda.nv)
    np.testing.assert_allclose(residual.target, [1.0, 2.0, 3.0] * task.error(config)[:3])
    np.testing.assert_allclose(
        residual.jacobian, np.diag([1.0, 2.0, 3.0]) @ config.frame_jacobian("ee", "site")[:3]
    )


def test_target_is_copied(panda: mujoco.MjModel) -> None:
    target = np.eye(4)
    task = qpik.PoseTask("ee")
    task.set_target(target)
    target[0, 3] = 5.0
    assert task.transform_target_to_world is not None
    assert task.transform_target_to_world[0, 3] == 0.0
    posture_target = qpik.Configuration(panda).q
    posture = qpik.PostureTask(panda)
    posture.set_target(posture_target)
    posture_target[0] = 1.0
    assert posture.target[0] == 0.0


def test_posture_defaults_to_home(panda: mujoco.MjModel) -> None:
    np.testing.assert_array_equal(qpik.PostureTask(panda).target, panda.key("home").qpos)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"position_cost": -1.0}, qpik.InvalidParameter, ">= 0"),
        ({"orientation_cost": [1.0, 2.0]}, qpik.InvalidShape, r"\(3,\)"),
        ({"position_cost": float("nan")}, qpik.NonFiniteValue, "finite"),
        ({"gain": 0.0}, qpik.InvalidParameter, r"\(0, 1\]"),
        ({"gain": 1.5}, qpik.InvalidParameter, r"\(0, 1\]"),
        ({"gain": "fast"}, qpik.InvalidParameter, "number"),
        ({"kind": "joint"}, qpik.InvalidParameter, "'body', 'site' or 'geom'"),
        ({"frame": 3}, qpik.InvalidParameter, "frame name"),
    ],
)
def test_bad_pose_task_arguments(kwargs: dict[str, object], error: type, message: str) -> None:
    arguments: dict[str, object] = {"frame": "ee"} | kwargs
    with pytest.raises(error, match=message):
        qpik.PoseTask(**arguments)  # type: ignore[arg-type]


def test_bad_posture_arguments(panda: mujoco.MjModel) -> None:
    with pytest.raises(qpik.InvalidShape, match=r"\(7,\)"):
        qpik.PostureTask(panda, cost=[1.0, 2.0])
    with pytest.raises(qpik.InvalidParameter, match=">= 0"):
        qpik.PostureTask(panda, cost=-0.1)
    posture = qpik.PostureTask(panda)
    with pytest.raises(qpik.InvalidShape, match=r"\(7,\)"):
        posture.set_target(np.zeros(3))
    with pytest.raises(qpik.NonFiniteValue):
        posture.set_target(np.full(7, np.inf))


def test_pose_task_without_target_says_so(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    with pytest.raises(qpik.InvalidTarget, match="set_target"):
        qpik.PoseTask("ee").error(config)
    with pytest.raises(qpik.InvalidFrame, match="'ee'"):
        qpik.PoseTask("tool").error(config)
