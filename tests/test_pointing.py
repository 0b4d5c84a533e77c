"""AxisAlignTask and LookAtTask: a frame's local axis onto a world direction or at a point."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import finite_difference

import qpik
from qpik import compiled
from qpik.solve import random_configuration
from qpik.tasks.axis_align import axis_angle
from qpik.tasks.look_at import SHORTEST_SIGHT

BALL = """
<mujoco><worldbody><body name="b"><joint type="ball"/><geom size="0.1" mass="1"/>
<site name="s" quat="0.9 0.1 0.3 0.2"/></body></worldbody></mujoco>
"""
"""A body on a ball joint: its joint velocities are its angular velocity (in its own frame), so
the least-norm step is the least rotation."""


def unit(v: list[float]) -> np.ndarray:
    return np.asarray(v) / np.linalg.norm(v)


def ee_axis(config: qpik.Configuration) -> np.ndarray:
    return config.frame_pose("ee")[:3, 2]


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    k = qpik.se3.skew(axis)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


def twist(rotation_start: np.ndarray, rotation_end: np.ndarray, axis: np.ndarray) -> float:
    """The angle [rad] of the rotation about the start's world axis ``a0 = R0 axis`` that is left
    of ``R1 R0ᵀ`` once the least rotation taking ``a0`` to ``a1 = R1 axis`` is taken out."""
    a0, a1 = rotation_start @ axis, rotation_end @ axis
    swing = rotation_about(unit(np.cross(a0, a1)), axis_angle(a0, a1))
    rest = swing.T @ rotation_end @ rotation_start.T  # a rotation about a0
    return float(qpik.se3.log_rotation(rest) @ a0)


def test_the_error_is_the_direction_minus_the_world_axis() -> None:
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    task = qpik.AxisAlignTask("ee", "site", axis=[0.0, 2.0, 0.0], direction=[3.0, 0.0, 4.0])
    np.testing.assert_allclose(task.axis, [0.0, 1.0, 0.0])
    np.testing.assert_allclose(task.direction, [0.6, 0.0, 0.8])
    rotation = config.frame_pose("ee")[:3, :3]
    np.testing.assert_allclose(task.error(config), [0.6, 0.0, 0.8] - rotation[:, 1], atol=1e-15)
    angle = np.arccos(rotation[:, 1] @ [0.6, 0.0, 0.8])
    assert task.goal_error(config) == pytest.approx((0.0, angle), abs=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-4, 1.0, np.pi - 1e-3])
def test_the_jacobian_holds_near_and_at_alignment(angle: float) -> None:
    """Finite differences of :math:`-e` at an angle of 0 (aligned), 1e-4, 1 rad and near the
    antipode, for both tasks; aligned, :math:`J` has rank 2."""
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    a = ee_axis(config)
    tilt = unit(np.cross(a, [1.0, 0.0, 0.0]))
    direction = rotation_about(tilt, angle) @ a
    position = config.frame_pose("ee")[:3, 3]
    tasks = [
        qpik.AxisAlignTask("ee", "site", direction=direction),
        qpik.LookAtTask("ee", "site", point=position + 0.7 * direction),
    ]
    rng = np.random.default_rng(0)
    for task in tasks:
        assert task.goal_error(config)[1] == pytest.approx(angle, abs=1e-9)
        jacobian = task.jacobian(config)
        for _ in range(3):
            v = rng.normal(size=model.nv)
            fd = finite_difference(task, config, v)
            np.testing.assert_allclose(jacobian @ v, fd, rtol=1e-5, atol=2e-7)
        if angle == 0.0:
            assert np.linalg.matrix_rank(jacobian, tol=1e-9) == 2


def test_axis_align_converges_on_the_panda_in_few_iterations() -> None:
    """The ee site's z axis, 36° off, onto a world direction: within 1e-6 rad in <= 20
    iterations of solve, on the compiled path."""
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    direction = unit([0.5, 0.3, -0.8])
    task = qpik.AxisAlignTask("ee", "site", axis=[0.0, 0.0, 1.0], direction=direction)
    assert axis_angle(ee_axis(config), direction) > 0.6
    limits = [qpik.JointPositionLimit(model)]
    assert isinstance(qpik.step(config, [task], 0.01, limits).computed, compiled.CompiledStep)
    solution = qpik.solve(config, [task], limits=limits, tol=1e-6, max_iters=20)
    assert solution.converged and solution.iterations <= 20
    assert axis_angle(ee_axis(qpik.Configuration(model, solution.q)), direction) <= 1e-6


def test_the_roll_about_the_axis_is_in_the_jacobians_null_space() -> None:
    """On the Panda: a joint motion that only rolls the ee about its axis (``J_ω v = a``, its
    translation free) leaves the error unchanged to first order, ``J v = 0``."""
    model = qpik.load_robot("panda")
    rng = np.random.default_rng(1)
    for _ in range(3):
        config = qpik.Configuration(model, random_configuration(model, rng))
        task = qpik.AxisAlignTask("ee", "site", direction=rng.normal(size=3))
        a = ee_axis(config)
        v = np.linalg.lstsq(config.frame_jacobian("ee")[3:], a, rcond=None)[0]
        np.testing.assert_allclose(config.frame_jacobian("ee")[3:] @ v, a, atol=1e-12)
        np.testing.assert_allclose(task.jacobian(config) @ v, 0.0, atol=1e-12)


def test_the_roll_is_untouched_where_the_step_is_the_least_rotation() -> None:
    """On a ball joint the joints' metric is the rotation's: a step has no component about the
    axis (to the rounding of the damped solve, κ(H) ε), and solve ends at the least rotation
    of the start that aligns the axis, no roll added (to 1e-9 rad), from 82° away."""
    model = mujoco.MjModel.from_xml_string(BALL)
    config = qpik.Configuration(model)
    axis = unit([0.3, -0.2, 1.0])
    task = qpik.AxisAlignTask("s", "site", axis=axis, direction=[0.2, 0.9, 0.1])
    start = config.frame_pose("s")[:3, :3]
    result = qpik.step(config, [task], 0.01, damping=1e-2)
    angular = config.frame_jacobian("s")[3:] @ result.dq
    assert abs(angular @ (start @ axis)) <= 1e-10 * np.linalg.norm(angular)
    solution = qpik.solve(config, [task], tol=1e-6, damping=1e-2)
    assert solution.converged
    end = qpik.Configuration(model, solution.q).frame_pose("s")[:3, :3]
    assert abs(twist(start, end, axis)) <= 1e-9


def test_at_the_antipode_the_step_is_zero() -> None:
    """:math:`e = 2d` lies along :math:`a`, out of :math:`J`'s range: a stationary point."""
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    task = qpik.AxisAlignTask("ee", "site", direction=-ee_axis(config))
    assert task.goal_error(config)[1] == pytest.approx(np.pi)
    np.testing.assert_allclose(qpik.step(config, [task], 0.01).dq, 0.0, atol=1e-12)


def test_look_at_on_the_humanoids_head_follows_a_moving_point() -> None:
    """The head site's x axis at a point 1.5 m ahead moving sideways at 0.5 m/s, one step per
    tick at 100 Hz: the angle to the point's new position before each step (the lag) stays
    < 1e-2 rad, and after it < 1e-4 rad."""
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    dt, velocity = 0.01, np.array([0.0, 0.5, 0.0])
    start = config.frame_pose("head")[:3, 3] + [1.5, 0.0, 0.0]
    task = qpik.LookAtTask("head", "site", axis=[1.0, 0.0, 0.0], point=start)
    limits = [qpik.JointPositionLimit(model)]
    lag, after = [], []
    for tick in range(1, 101):
        task.set_target(start + velocity * tick * dt)
        lag.append(task.goal_error(config)[1])
        result = qpik.step(config, [task], dt, limits)
        config.integrate(result.dq)
        after.append(task.goal_error(config)[1])
    assert isinstance(result.computed, compiled.CompiledStep)
    assert max(lag) < 1e-2
    assert max(after) < 1e-4


def test_a_point_at_the_frames_origin_asks_for_nothing() -> None:
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    task = qpik.LookAtTask("ee", "site", point=config.frame_pose("ee")[:3, 3])
    np.testing.assert_array_equal(task.error(config), 0.0)
    np.testing.assert_array_equal(task.jacobian(config), 0.0)
    assert task.goal_error(config) == (0.0, 0.0)
    result = qpik.step(config, [task], 0.01)
    assert isinstance(result.computed, compiled.CompiledStep)
    np.testing.assert_array_equal(result.dq, 0.0)
    assert SHORTEST_SIGHT > 0.0


@pytest.mark.parametrize(
    ("arguments", "name"),
    [
        ({"axis": [0.0, 0.0, 0.0]}, "axis"),
        ({"direction": [0.0, 0.0, 0.0]}, "direction"),
        ({"direction": [np.inf, 0.0, 0.0]}, "direction"),
        ({"axis": [1.0, 0.0]}, "axis"),
        ({"cost": [1.0, 1.0, 1.0]}, "cost"),
        ({"kind": "joint"}, "kind"),
    ],
)
def test_bad_axis_align_arguments_are_refused(arguments: dict[str, object], name: str) -> None:
    with pytest.raises(qpik.QpikError, match=name):
        qpik.AxisAlignTask("ee", **{"direction": [0.0, 0.0, 1.0]} | arguments)  # type: ignore[arg-type]


def test_bad_targets_are_refused_and_a_missing_one_is_named() -> None:
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    align, look = qpik.AxisAlignTask("ee"), qpik.LookAtTask("ee")
    with pytest.raises(qpik.InvalidParameter, match="direction"):
        align.set_target([0.0, 0.0, 0.0])
    with pytest.raises(qpik.NonFiniteValue, match="point"):
        look.set_target([np.nan, 0.0, 0.0])
    for task in (align, look):
        with pytest.raises(qpik.InvalidTarget, match="set_target"):
            qpik.step(config, [task], 0.01)
        with pytest.raises(qpik.InvalidTarget, match="set_target"):
            task.error(config)


def cone_start(model: mujoco.MjModel, direction: list[float]) -> qpik.Configuration:
    """The Panda with its ee's z axis along ``direction``."""
    config = qpik.Configuration(model)
    task = qpik.AxisAlignTask("ee", "site", direction=direction)
    return qpik.Configuration(model, qpik.solve(config, [task], tol=1e-9).q)


def test_a_cone_limit_turns_the_axis_back_and_holds_it_on_the_edge() -> None:
    """The ee's z axis 0.64 rad from straight down, a cone of 0.3 rad, a posture holding it
    there: each step turns it back by max_step (0.05 rad), then it stays on the edge."""
    model = qpik.load_robot("panda")
    config = cone_start(model, [0.6, 0.0, -0.8])
    cone = qpik.ConeLimit(model, "ee", "site", direction=[0, 0, -1], max_angle=0.3)
    start = cone.angle(config)
    assert start == pytest.approx(np.arctan2(0.6, 0.8))
    posture = qpik.PostureTask(model, cost=1e-2)
    posture.set_target(config.q)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), cone]
    for k in range(1, 16):
        result = qpik.step(config, [posture], 0.01, limits)
        config.integrate(result.dq)
        assert isinstance(result.computed, compiled.CompiledStep)
        assert cone.angle(config) <= max(start - 0.05 * k + 1e-4, 0.3 + 1e-9)
        assert [a.label for a in result.active] == ["site ee cone"]
    assert cone.angle(config) == pytest.approx(0.3, abs=1e-9)
    violation = cone.violation(config.q, np.zeros(model.nv), 0.01)
    assert violation.keys() == {"cone [rad]"}
    assert violation["cone [rad]"] <= 1e-15  # on the edge: its row held to roundoff


def test_a_cone_limit_holds_against_a_pull_that_circles_outside_it() -> None:
    """An axis-align task pulls the ee's z axis toward a direction 0.8 rad from straight down
    that circles once a second, at the Panda's joint speeds; a 0.3 rad cone keeps the axis
    within 0.02 rad of its edge (the second-order angle a step along the edge gains, which the
    next step takes back), where without it the axis follows the pull out to 0.8 rad."""
    model = qpik.load_robot("panda")
    tilt, steps = 0.8, 300
    cone = qpik.ConeLimit(model, "ee", "site", direction=[0, 0, -1], max_angle=0.3)
    outcomes = []
    for limits in ([], [cone]):
        config = qpik.Configuration(model)
        task = qpik.AxisAlignTask("ee", "site", direction=[0, 0, -1])
        tasks = [task, qpik.PostureTask(model, cost=1e-3)]
        limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), *limits]
        angles = []
        for k in range(steps):
            phi = 2 * np.pi * k / 100
            task.set_target([np.sin(tilt) * np.cos(phi), np.sin(tilt) * np.sin(phi), -np.cos(tilt)])
            config.integrate(qpik.step(config, tasks, 0.01, limits).dq)
            angles.append(cone.angle(config))
        outcomes.append(max(angles))
    free, held = outcomes
    assert free > 0.7
    assert held < 0.3 + 0.02


@pytest.mark.parametrize(
    ("arguments", "name"),
    [
        ({"max_angle": 0.0}, "max_angle"),
        ({"max_angle": np.pi}, "max_angle"),
        ({"max_step": 0.0}, "max_step"),
        ({"direction": [0.0, 0.0, 0.0]}, "direction"),
        ({"axis": [0.0, 0.0, 0.0]}, "axis"),
        ({"frame": "nose"}, "nose"),
    ],
)
def test_bad_cone_arguments_are_refused(arguments: dict[str, object], name: str) -> None:
    model = qpik.load_robot("panda")
    with pytest.raises(qpik.QpikError, match=name):
        qpik.ConeLimit(model, **{"frame": "ee"} | arguments)  # type: ignore[arg-type]


class PythonAxisAlign(qpik.AxisAlignTask):
    """A subclass: the compiled path leaves it, and the whole solve, to Python."""


def test_a_compiled_solve_with_pointing_goals_equals_the_python_loop() -> None:
    """The humanoid looks at a point while its right hand's x axis turns onto a direction and
    its head's z axis stays within 0.1 rad of up (which binds): the compiled solve (goal errors
    in the core) and the Python reference take the same iterations to the same configurations."""
    model = qpik.load_robot("humanoid")
    start = qpik.Configuration(model)
    point = start.frame_pose("head")[:3, 3] + [1.0, 0.6, 0.3]
    limits = [
        qpik.JointPositionLimit(model),
        qpik.JointVelocityLimit(model),
        qpik.ConeLimit(model, "head", "site", axis=[0, 0, 1], direction=[0, 0, 1], max_angle=0.1),
    ]
    results = []
    for align in (qpik.AxisAlignTask, PythonAxisAlign):
        hand = align("right_hand", "site", axis=[1, 0, 0], direction=[0.3, -0.2, -1.0])
        look = qpik.LookAtTask("head", "site", axis=[1, 0, 0], point=point)
        damping = qpik.DampingTask(model, cost=1e-3)
        config = qpik.Configuration(model)
        results.append(qpik.solve(config, [hand, look, damping], limits, tol=1e-6, max_iters=80))
    ours, theirs = results
    assert ours.converged
    assert limits[2].angle(qpik.Configuration(model, ours.q)) == pytest.approx(0.1, abs=1e-6)
    assert (ours.iterations, ours.converged) == (theirs.iterations, theirs.converged)
    np.testing.assert_allclose(ours.trajectory, theirs.trajectory, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ours.error_history, theirs.error_history, rtol=0, atol=1e-9)
