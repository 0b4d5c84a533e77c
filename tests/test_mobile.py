"""Mobile bases: no lateral slip as a hard constraint, wheel speeds, the heading task, the polar
baseline, whole-body reach, and the constraint plumbing they ride on."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import finite_difference, solver_params
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import qpik
from qpik.experiments.scenario import load_scenario
from qpik.mobile.baselines import UnicycleCommand, polar_controller, unicycle_step

ROOT = Path(__file__).resolve().parents[1]
MODEL = qpik.load_robot("diffdrive_arm")
DT = 0.01
ARM_POSTURE = [0.0, 0.0, 0.0] + [1e-2] * 6
GOALS = {
    "ahead left": (2.0, 1.5, 0.5),
    "behind left": (-2.0, 1.5, 1.0),
    "behind right": (-2.0, -1.5, -2.0),
    "ahead right": (2.0, -1.5, -0.3),
    "straight behind": (-2.0, 0.0, 0.0),
    "sideways": (0.0, 1.5, 0.0),
}
TEXTBOOK_GAINS = [(1.0, 5.0, -4.0), (3.0, 8.0, -1.5)]


def lateral_slip(q: np.ndarray, dq: np.ndarray) -> float:
    """|-sin(theta) dx + cos(theta) dy| with theta the yaw before the step (written out here)."""
    return abs(-np.sin(q[2]) * dq[0] + np.cos(q[2]) * dq[1])


def wrap(angle: float) -> float:
    """``angle`` [rad] in (-pi, pi]."""
    return float(np.angle(np.exp(1j * angle)))


def steps(result: qpik.SolveResult) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each step of a run: the configuration before it and its displacement."""
    return list(zip(result.trajectory[:-1], result.displacements, strict=True))


def largest_slip(result: qpik.SolveResult) -> float:
    return max(lateral_slip(q, dq) for q, dq in steps(result))


def drive(
    goal: tuple[float, float, float],
    limits: list[qpik.Limit],
    solver: str = "daqp",
    max_iters: int = 3000,
) -> qpik.SolveResult:
    """Drive the base from home to ``goal``: a position task and the heading task with the rates
    k_rho = 2, k_alpha = 10, k_beta = -8 [1/s] at dt = 0.01 s, the arm held by a posture task."""
    config = qpik.Configuration(MODEL)
    position = qpik.PoseTask("base", "body", position_cost=[1, 1, 0], orientation_cost=0, gain=0.02)
    target = config.frame_pose("base", "body")
    target[:2, 3] = goal[:2]
    position.set_target(target)
    heading = qpik.BaseHeadingTask(MODEL, bearing_gain=0.18, heading_gain=-0.08)
    heading.set_goal(*goal)
    posture = qpik.PostureTask(MODEL, cost=ARM_POSTURE)
    return qpik.solve(
        config,
        [position, heading, posture],
        limits,
        dt=DT,
        solver=solver,
        tol=1e-3,
        max_iters=max_iters,
    )


def base_limits(max_wheel_speed: float | None = 10.0) -> list[qpik.Limit]:
    return [
        qpik.DiffDriveBase(MODEL, max_wheel_speed=max_wheel_speed),
        qpik.JointVelocityLimit(MODEL),
    ]


@pytest.mark.parametrize("max_wheel_speed", [None, 6.0])
@pytest.mark.parametrize("solver", solver_params())
def test_no_lateral_slip_on_whole_runs(solver: str, max_wheel_speed: float | None) -> None:
    limits = base_limits(max_wheel_speed)
    result = drive((-1.0, 0.8, 2.0), limits, solver)
    assert result.converged
    assert largest_slip(result) <= 1e-9
    base = limits[0]
    assert isinstance(base, qpik.DiffDriveBase)
    speeds = np.array([base.wheel_speeds(q, dq, DT) for q, dq in steps(result)])
    if max_wheel_speed is None:
        assert np.abs(speeds).max() > 10.0, "unbounded wheels run faster than the bound below"
    else:
        assert np.abs(speeds).max() <= max_wheel_speed + 1e-9
        assert np.abs(speeds).max() >= max_wheel_speed - 1e-6, "the wheel limit must bind"


@pytest.mark.parametrize("name", GOALS)
def test_base_reaches_goals_in_every_direction(name: str) -> None:
    goal = GOALS[name]
    result = drive(goal, base_limits())
    x, y, theta = result.q[:3]
    assert np.hypot(x - goal[0], y - goal[1]) <= 0.01
    assert abs(wrap(theta - goal[2])) <= np.radians(1.0)
    assert result.converged  # to 1 mm and 1e-3 rad, tighter than the 1 cm and 1 degree above
    assert largest_slip(result) <= 1e-9


def test_goal_straight_behind_is_reached_backing_up() -> None:
    limits = base_limits()
    result = drive(GOALS["straight behind"], limits)
    base = limits[0]
    assert isinstance(base, qpik.DiffDriveBase)
    forward = [base.velocity(q, dq, DT).forward for q, dq in steps(result)]
    assert max(forward) <= 1e-12 and min(forward) < -0.5
    np.testing.assert_allclose(result.trajectory[:, 2], 0.0, atol=1e-12)  # never turns


def test_whole_body_reach_drives_the_base_without_slip() -> None:
    scenario = load_scenario(ROOT / "tasks" / "diffdrive_whole_body_reach.toml")
    result = scenario.run()
    assert result.converged
    ee = scenario.tasks[0]
    assert isinstance(ee, qpik.PoseTask) and ee.transform_target_to_world is not None
    final = qpik.Configuration(MODEL, result.q)
    assert np.linalg.norm(ee.error(final)[:3]) <= 1e-4
    home = qpik.Configuration(MODEL)
    arm_base = home.frame_pose("shoulder_link", "body")[:3, 3]
    assert np.linalg.norm(ee.transform_target_to_world[:3, 3] - arm_base) > 2.0, "beyond reach"
    assert np.hypot(*result.q[:2]) > 2.0, "the base drove"
    assert largest_slip(result) <= 1e-9


def test_without_the_base_limit_the_same_reach_slides_sideways() -> None:
    scenario = load_scenario(ROOT / "tasks" / "diffdrive_whole_body_reach.toml")
    scenario.limits = [lim for lim in scenario.limits if not isinstance(lim, qpik.DiffDriveBase)]
    result = scenario.run()
    assert result.converged
    assert largest_slip(result) > 1e-3


@pytest.mark.parametrize("gains", TEXTBOOK_GAINS)
@pytest.mark.parametrize("name", GOALS)
def test_polar_controller_converges_from_the_same_starts(
    name: str, gains: tuple[float, float, float]
) -> None:
    goal = np.array(GOALS[name])
    pose = np.zeros(3)
    for _ in range(2000):  # until within 1 mm and 1e-3 rad, as solve() judges the QP runs
        if np.hypot(*(pose[:2] - goal[:2])) <= 1e-3 and abs(wrap(pose[2] - goal[2])) <= 1e-3:
            break
        pose = unicycle_step(pose, polar_controller(pose, goal, *gains), DT)
    assert np.hypot(*(pose[:2] - goal[:2])) <= 0.01
    assert abs(wrap(pose[2] - goal[2])) <= np.radians(1.0)


def test_polar_controller_is_the_published_law_on_sampled_poses() -> None:
    rng = np.random.default_rng(11)
    k_rho, k_alpha, k_beta = 1.3, 4.0, -2.5
    seed_form = 0
    for _ in range(300):
        pose, goal = rng.uniform([-3, -3, -4], [3, 3, 4]), rng.uniform([-3, -3, -4], [3, 3, 4])
        dx, dy = goal[:2] - pose[:2]
        rho = np.hypot(dx, dy)
        alpha = wrap(np.arctan2(dy, dx) - pose[2])
        v = k_rho * rho
        if np.cos(alpha) < 0.0:  # goal behind: back up, bearing seen from the back
            alpha, v = wrap(alpha + np.pi), -v
        eta = wrap(goal[2] - pose[2])
        beta = wrap(eta - alpha)
        command = polar_controller(pose, goal, k_rho, k_alpha, k_beta)
        assert command.forward == pytest.approx(v, abs=1e-12)
        assert command.yaw_rate == pytest.approx(k_alpha * alpha + k_beta * beta, abs=1e-12)
        if abs(eta - alpha) < np.pi:  # the seed's form p2 alpha + p3 eta, without a wrap
            p2, p3 = k_alpha - k_beta, k_beta
            assert command.yaw_rate == pytest.approx(p2 * alpha + p3 * eta, abs=1e-12)
            seed_form += 1
    assert seed_form > 100


@settings(max_examples=200, deadline=None)
@given(
    pose=arrays(float, 3, elements=st.floats(-10.0, 10.0)),
    goal=arrays(float, 3, elements=st.floats(-10.0, 10.0)),
)
def test_polar_coordinates_ranges_and_direction(pose: np.ndarray, goal: np.ndarray) -> None:
    polar = qpik.polar_coordinates(pose, goal)
    assert -np.pi / 2 < polar.bearing <= np.pi / 2
    assert -np.pi < polar.approach <= np.pi and -np.pi < polar.heading_error <= np.pi
    assert abs(wrap(polar.bearing + polar.approach - polar.heading_error)) <= 1e-9
    ahead = np.dot(goal[:2] - pose[:2], [np.cos(pose[2]), np.sin(pose[2])])
    if abs(ahead) > 1e-9:
        assert polar.direction == np.sign(ahead)
    assert polar.distance == pytest.approx(np.hypot(*(goal[:2] - pose[:2])))


def test_unicycle_step_follows_the_arc() -> None:
    command = UnicycleCommand(forward=1.0, yaw_rate=np.pi / 2)
    pose = unicycle_step([0.0, 0.0, 0.0], command, 1.0)  # a quarter circle of radius 2/pi
    np.testing.assert_allclose(pose, [2 / np.pi, 2 / np.pi, np.pi / 2], atol=1e-12)
    np.testing.assert_allclose(
        unicycle_step([1, 2, 3], UnicycleCommand(0.5, 0.0), 2.0)[:2],
        [1 + np.cos(3), 2 + np.sin(3)],
        atol=1e-12,
    )


def test_base_heading_jacobian_is_the_yaw_derivative() -> None:
    """The yaw row matches finite differences along the yaw; x, y and the arm get nothing."""
    rng = np.random.default_rng(12)
    task = qpik.BaseHeadingTask(MODEL, bearing_gain=0.07, heading_gain=-0.02, blend_radius=0.3)
    config = qpik.Configuration(MODEL)
    checked = {"far": 0, "blend": 0, "at goal": 0}
    yaw = np.eye(MODEL.nv)[2]
    for trial in range(60):
        q = config.q
        q[:3] = rng.uniform([-2, -2, -np.pi], [2, 2, np.pi])
        offset = {0: 0.0, 1: rng.uniform(0.01, 0.3)}.get(trial % 3, rng.uniform(0.3, 3.0))
        direction = rng.uniform(-np.pi, np.pi)
        goal = q[:2] + offset * np.array([np.cos(direction), np.sin(direction)])
        task.set_goal(goal[0], goal[1], rng.uniform(-np.pi, np.pi))
        config.update(q)
        polar = task.polar(config)
        # Stay clear of the law's jumps: the bearing's switch between front and back, and the
        # wraps of the approach and the heading error at +-pi.
        if offset > 0 and (
            abs(abs(polar.bearing) - np.pi / 2) < 1e-3
            or abs(abs(polar.approach) - np.pi) < 1e-3
            or abs(abs(polar.heading_error) - np.pi) < 1e-3
        ):
            continue
        turn = rng.normal() * yaw
        jacobian = task.jacobian(config)
        np.testing.assert_allclose(
            jacobian @ turn, finite_difference(task, config, turn), atol=1e-6
        )
        np.testing.assert_array_equal(jacobian[0], yaw)
        checked[["at goal", "blend", "far"][min(trial % 3, 2)]] += 1
    assert min(checked.values()) >= 15


def first_forward_speed(result: qpik.SolveResult, base: qpik.DiffDriveBase) -> float:
    """The forward speed [m/s] of the first step that moves the base, 0 if none does."""
    for q, dq in steps(result):
        forward = base.velocity(q, dq, DT).forward
        if abs(forward) > 1e-9:
            return forward
    return 0.0


@pytest.mark.parametrize(
    "goal",
    [
        GOALS["behind left"],
        GOALS["behind right"],
        (-1.0, 0.5, 0.5),
    ],  # docs/mobile-bases.md's example
)
def test_goal_behind_backs_up_from_the_first_step(goal: tuple[float, float, float]) -> None:
    """With the yaw speed bound binding from the start, the base still backs up at once."""
    limits = base_limits()
    result = drive(goal, limits)
    base = limits[0]
    assert isinstance(base, qpik.DiffDriveBase)
    assert result.converged
    start = result.trajectory[0]
    assert np.cos(start[2]) * (goal[0] - start[0]) + np.sin(start[2]) * (goal[1] - start[1]) < 0
    assert any(a.label == "base_yaw" for a in result.steps[0].active), "the yaw speed binds"
    assert base.velocity(start, result.displacements[0], DT).forward < -0.1


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_parking_to_one_side_never_moves_to_the_other(side: float) -> None:
    """Park 1 m to the right (or left), same heading. The first step turns on the spot (the goal
    is square to the heading, so the position task asks nothing along it); from then on the
    base has its front (left) or its back (right) turned toward the goal and drives that way,
    which moves it only toward the goal's side. The bound, 1e-9 m, is the rounding the no-slip
    test allows; with the bearing's x, y terms in the heading Jacobian the base first went
    0.16 m the wrong way."""
    limits = base_limits()
    result = drive((0.0, side, 0.0), limits)
    assert result.converged
    wrong_way = -side * result.trajectory[:, 1]
    assert wrong_way.max() <= 1e-9
    np.testing.assert_array_equal(result.displacements[0][:2], 0.0)
    base = limits[0]
    assert isinstance(base, qpik.DiffDriveBase)
    assert np.sign(first_forward_speed(result, base)) == side


def test_base_heading_error_is_the_law() -> None:
    task = qpik.BaseHeadingTask(MODEL, bearing_gain=0.08, heading_gain=-0.03, blend_radius=0.1)
    config = qpik.Configuration(MODEL, [1.0, 2.0, 0.3] + [0.0] * 6)
    task.set_goal(3.0, 3.0, 1.2)  # 2.2 m away, ahead: the plain law
    alpha = np.arctan2(1.0, 2.0) - 0.3
    eta = 1.2 - 0.3
    residual = task.residual(config)
    assert task.gain == pytest.approx(0.05)
    assert residual.target[0] == pytest.approx(0.08 * alpha - 0.03 * eta)  # p2 alpha + p3 eta
    np.testing.assert_array_equal(residual.jacobian[0, 2:], np.eye(7)[0])  # yaw, no arm
    task.set_goal(1.0, 2.0, 1.2)  # at the goal position: turn on the spot by (p2 + p3) eta
    assert task.residual(config).target[0] == pytest.approx(0.05 * eta)
    for rho in (0.02, 0.0999, 0.1001):  # the heading error alone within the blend radius 0.1
        task.set_goal(1.0 + 0.6 * rho, 2.0 + 0.8 * rho, 1.2)
        polar = task.polar(config)
        far = polar.bearing - 0.6 * polar.approach  # alpha + p3 / (p2 + p3) beta
        assert task.error(config)[0] == pytest.approx(polar.heading_error if rho < 0.1 else far)
    np.testing.assert_array_equal(task.jacobian(config)[0, :3], [0, 0, 1])
    task.set_goal(1.0, 2.0, 0.3)
    np.testing.assert_array_equal(task.error(config), [0.0])  # satisfied: no motion asked


def test_diff_drive_rows_and_helpers() -> None:
    base = qpik.DiffDriveBase(MODEL, max_wheel_speed=8.0)
    assert (base.wheel_radius, base.track_width) == (0.1, 0.5)  # read from the model
    theta = 0.7
    config = qpik.Configuration(MODEL, [0.5, -0.2, theta] + [0.0] * 6)
    equality = base.equality(config, DT)
    np.testing.assert_allclose(equality.matrix, [[-np.sin(theta), np.cos(theta)] + [0.0] * 7])
    np.testing.assert_array_equal(equality.vector, [0.0])
    inequality = base.inequality(config, DT)
    assert inequality is not None and inequality.matrix.shape == (4, 9)
    np.testing.assert_allclose(inequality.vector, 0.1 * 8.0 * DT)
    dq = np.zeros(9)
    dq[:3] = 0.004 * np.cos(theta), 0.004 * np.sin(theta), 0.01  # v = 0.4 m/s, w = 1 rad/s
    velocity = base.velocity(config.q, dq, DT)
    assert velocity == pytest.approx((0.4, 0.0, 1.0))
    left, right = base.wheel_speeds(config.q, dq, DT)
    assert (left, right) == pytest.approx(((0.4 - 0.25) / 0.1, (0.4 + 0.25) / 0.1))
    assert base.wheel_speed_violation(config.q, dq, DT) == 0.0
    assert base.wheel_speed_violation(config.q, 2 * dq, DT) == pytest.approx(13.0 - 8.0)
    np.testing.assert_array_less(inequality.matrix @ dq, inequality.vector + 1e-15)
    assert qpik.DiffDriveBase(MODEL).inequality(config, DT) is None


class SumToZero(qpik.Limit):
    """Equality Δq1 + Δq2 = 0 and inequality Δq1 <= 0.05, for the plumbing test."""

    def equality(self, config: qpik.Configuration, dt: float) -> qpik.Equality:
        return qpik.Equality(np.array([[1.0, 1.0]]), np.zeros(1))

    def inequality(self, config: qpik.Configuration, dt: float) -> qpik.Inequality:
        return qpik.Inequality(np.array([[1.0, 0.0]]), np.array([0.05]))


@pytest.mark.parametrize("solver", solver_params())
def test_equality_and_inequality_rows_reach_every_backend(solver: str) -> None:
    model = qpik.load_robot("planar_2link")
    config = qpik.Configuration(model)
    posture = qpik.PostureTask(model, cost=1.0)
    posture.set_target(config.q + np.array([0.3, 0.1]))
    free = qpik.step(config, [posture], DT, limits=[qpik.JointVelocityLimit(model)])
    assert free.problem.equality is None and free.problem.inequality is None
    result = qpik.step(config, [posture], DT, limits=[SumToZero()], solver=solver)
    assert result.dq.sum() == pytest.approx(0.0, abs=1e-9)
    assert result.dq[0] <= 0.05 + 1e-9
    np.testing.assert_allclose(result.dq, [0.05, -0.05], atol=1e-6)  # the inequality binds
    ignored = qpik.step(config, [posture], DT, limits=[SumToZero()], method="dls")
    assert ignored.limits_ignored and ignored.dq.sum() > 0.3


def test_diffdrive_arm_model() -> None:
    assert "diffdrive_arm" in qpik.bundled_robots()
    names = [MODEL.joint(j).name for j in range(3)]
    assert names == ["base_x", "base_y", "base_yaw"]
    np.testing.assert_allclose(qpik.JointVelocityLimit(MODEL).max_velocity[:3], [1.0, 1.0, 2.0])
    assert MODEL.jnt_limited[3:].all() and not MODEL.jnt_limited[:3].any()
    config = qpik.Configuration(MODEL)
    np.testing.assert_allclose(config.frame_pose("base", "body")[:3, 3], [0.0, 0.0, 0.1])
    config.update(np.r_[1.0, -2.0, 0.4, MODEL.key("home").qpos[3:]])
    pose = config.frame_pose("base", "body")
    np.testing.assert_allclose(pose[:2, 0], [np.cos(0.4), np.sin(0.4)], atol=1e-12)  # its x


def planar_model(*joints: tuple[str, str, str]) -> mujoco.MjModel:
    """One body, "base", with the joints ``(name, type, axis)`` in order."""
    xml = "".join(f'<joint name="{n}" type="{t}" axis="{a}"/>' for n, t, a in joints)
    return mujoco.MjModel.from_xml_string(
        f'<mujoco><worldbody><body name="base">{xml}<geom size=".1"/></body></worldbody></mujoco>'
    )


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"x": "base"}, qpik.InvalidJoint, "'base_x', 'base_y'"),
        ({"yaw": "base_x"}, qpik.InvalidJoint, "hinge joints are: 'base_yaw'"),
        ({"x": "base_yaw"}, qpik.InvalidJoint, "slide joints are: 'base_x', 'base_y'"),
        ({"x": "base_y", "y": "base_x"}, qpik.InvalidJoint, "world axis"),
        ({"yaw": "shoulder_pan_joint"}, qpik.InvalidJoint, "top of the kinematic tree"),
        ({"wheel_radius": -0.1}, qpik.InvalidParameter, "wheel_radius must be > 0"),
        ({"track_width": 0.0}, qpik.InvalidParameter, "track_width must be > 0"),
        ({"max_wheel_speed": np.nan}, qpik.NonFiniteValue, "max_wheel_speed"),
        ({"max_wheel_speed": -1.0}, qpik.InvalidParameter, ">= 0"),
        ({"max_wheel_speed": "fast"}, qpik.InvalidParameter, "number"),
    ],
)
def test_bad_diff_drive_arguments(kwargs: dict[str, object], error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        qpik.DiffDriveBase(MODEL, **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"bearing_gain": 0.0}, qpik.InvalidParameter, "bearing_gain must be > 0"),
        ({"bearing_gain": 0.9, "heading_gain": 0.2}, qpik.InvalidParameter, r"\(0, 1\]"),
        ({"bearing_gain": 0.1, "heading_gain": -0.2}, qpik.InvalidParameter, r"\(0, 1\]"),
        ({"heading_gain": np.inf}, qpik.NonFiniteValue, "heading_gain"),
        ({"blend_radius": 0.0}, qpik.InvalidParameter, "blend_radius must be > 0"),
        ({"cost": -1.0}, qpik.InvalidParameter, ">= 0"),
        ({"cost": [1.0, 2.0]}, qpik.InvalidParameter, "scalar"),
        ({"yaw": "yaw"}, qpik.InvalidJoint, "'base_yaw'"),
    ],
)
def test_bad_base_heading_arguments(kwargs: dict[str, object], error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        qpik.BaseHeadingTask(MODEL, **kwargs)  # type: ignore[arg-type]


def test_base_heading_goal_is_checked() -> None:
    task = qpik.BaseHeadingTask(MODEL)
    with pytest.raises(qpik.InvalidTarget, match="set_goal"):
        task.error(qpik.Configuration(MODEL))
    with pytest.raises(qpik.NonFiniteValue, match="goal"):
        task.set_goal(0.0, np.nan, 0.0)


@pytest.mark.parametrize(
    ("pose", "goal", "gains", "error", "message"),
    [
        ([0, 0, 0], [1, 1, 0], (0.0, 5.0, -1.0), qpik.InvalidParameter, "k_rho must be > 0"),
        ([0, 0, 0], [1, 1, 0], (1.0, 5.0, 0.0), qpik.InvalidParameter, "k_beta must be < 0"),
        ([0, 0, 0], [1, 1, 0], (2.0, 2.0, -1.0), qpik.InvalidParameter, "k_alpha must be > k_rho"),
        ([0, 0, 0], [1, 1, 0], (1.0, np.nan, -1.0), qpik.NonFiniteValue, "k_alpha"),
        ([0, 0], [1, 1, 0], (1.0, 5.0, -1.0), qpik.InvalidShape, "pose"),
        ([0, 0, 0], [1, np.inf, 0], (1.0, 5.0, -1.0), qpik.NonFiniteValue, "goal"),
    ],
)
def test_bad_polar_controller_arguments(
    pose: list[float], goal: list[float], gains: tuple[float, ...], error: type, message: str
) -> None:
    with pytest.raises(error, match=message):
        polar_controller(pose, goal, *gains)


def test_bad_unicycle_step() -> None:
    with pytest.raises(qpik.InvalidParameter, match="dt must be > 0"):
        unicycle_step([0, 0, 0], UnicycleCommand(1.0, 0.0), 0.0)


def test_models_that_are_not_a_planar_base_are_rejected() -> None:
    x, y = ("base_x", "slide", "1 0 0"), ("base_y", "slide", "0 1 0")
    yaw = ("base_yaw", "hinge", "0 0 1")
    bare = planar_model(x, y, yaw)
    with pytest.raises(qpik.MissingLimits, match="wheel_radius and track_width"):
        qpik.DiffDriveBase(bare, max_wheel_speed=5.0)
    no_wheels = qpik.DiffDriveBase(bare)  # the no-slip row needs no wheel data
    with pytest.raises(qpik.MissingLimits, match="wheel_radius"):
        no_wheels.wheel_speeds(np.zeros(3), np.ones(3), DT)
    assert qpik.DiffDriveBase(bare, wheel_radius=0.2, track_width=0.6, max_wheel_speed=5.0)
    with pytest.raises(qpik.InvalidJoint, match=r"'base_y' along the world axis \[0.0, 1.0, 0.0\]"):
        qpik.DiffDriveBase(planar_model(x, ("base_y", "slide", "0 0 1"), yaw))
    with pytest.raises(qpik.InvalidJoint, match="above 'base_yaw'"):
        qpik.BaseHeadingTask(planar_model(yaw, x, y))


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("[[limits]]\ntype = 'diff_drive'\nwheel_radus = 0.1", "did you mean 'wheel_radius'"),
        ("[[limits]]\ntype = 'diff_drive'\nmax_wheel_speed = -1.0", "max_wheel_speed must be >= 0"),
        ("[[tasks]]\ntype = 'base_heading'", r"\(base_heading\) needs either 'goal'"),
        ("[[tasks]]\ntype = 'base_heading'\ngoal = [1.0, 2.0]", r"goal must have shape \(3,\)"),
        (
            "[[tasks]]\ntype = 'base_heading'\ngoal = [1, 2, 0]\nyaw = 'turn'",
            "no hinge or slide joint named 'turn'",
        ),
    ],
)
def test_bad_mobile_scenarios(tmp_path: Path, entry: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(
        "robot = 'diffdrive_arm'\n[[tasks]]\ntype = 'pose'\nframe = 'base'\nkind = 'body'\n"
        f"orientation_cost = 0.0\nposition = [1.0, 0.0, 0.1]\n{entry}\n"
    )
    with pytest.raises(qpik.ScenarioError, match=message):
        load_scenario(path)


def test_plain_heading_turns_the_base_on_the_spot() -> None:
    model = qpik.load_robot("diffdrive_arm")
    config = qpik.Configuration(model)
    heading = qpik.BaseHeadingTask(model)
    heading.set_heading(1.2)
    start = config.q
    assert heading.error(config)[0] == pytest.approx(1.2 - start[2])
    jacobian = heading.jacobian(config)
    assert jacobian[0, 2] == 1.0 and np.count_nonzero(jacobian) == 1
    limits = [qpik.DiffDriveBase(model), qpik.JointVelocityLimit(model)]
    arm = qpik.PostureTask(model, cost=[0, 0, 0] + [1e-2] * 6)
    for _ in range(1500):
        config.integrate(qpik.step(config, [heading, arm], 0.01, limits=limits).dq)
    assert config.q[2] == pytest.approx(1.2, abs=np.radians(1.0))
    np.testing.assert_allclose(config.q[:2], start[:2], atol=1e-9)


def test_heading_jacobian_is_finite_next_to_the_goal() -> None:
    model = qpik.load_robot("diffdrive_arm")
    config = qpik.Configuration(model)
    q = config.q
    heading = qpik.BaseHeadingTask(model)
    for offset in (1e-170, 1e-9, 1e-4):
        heading.set_goal(q[0] + offset, q[1], 0.5)
        jacobian = heading.jacobian(config)
        assert np.all(np.isfinite(jacobian)) and jacobian[0, 2] == 1.0


PLANAR_BASE = planar_model(
    ("base_x", "slide", "1 0 0"), ("base_y", "slide", "0 1 0"), ("base_yaw", "hinge", "0 0 1")
)
PARKING_DT = 0.02
ISSUE_RATES = (2.5, 10.0, -8.0)  # k_rho, k_alpha, k_beta [1/s]: position gain 0.05, 0.36/-0.16
PARKING_LIMITS: dict[str, Callable[[], list[qpik.Limit]]] = {
    "yaw 1 rad/s": lambda: [
        qpik.DiffDriveBase(PLANAR_BASE),
        qpik.JointVelocityLimit(PLANAR_BASE, {"base_yaw": 1.0}),
    ],
    "yaw 0.5 rad/s": lambda: [
        qpik.DiffDriveBase(PLANAR_BASE),
        qpik.JointVelocityLimit(PLANAR_BASE, {"base_yaw": 0.5}),
    ],
    "wheels 3 rad/s": lambda: [
        qpik.DiffDriveBase(PLANAR_BASE, wheel_radius=0.1, track_width=0.5, max_wheel_speed=3.0)
    ],
    "linear 0.3 m/s": lambda: [
        qpik.DiffDriveBase(PLANAR_BASE),
        qpik.JointVelocityLimit(PLANAR_BASE, {"base_x": 0.3, "base_y": 0.3}),
    ],
}


def park(
    goal: tuple[float, float, float],
    limits: list[qpik.Limit],
    rates: tuple[float, float, float] = ISSUE_RATES,
) -> qpik.SolveResult:
    """Drive the bare planar base from the origin to ``goal`` for 60 s (3000 steps of 0.02 s),
    or until within 1e-4 m and rad, with the law's rates ``(k_rho, k_alpha, k_beta)`` [1/s]."""
    k_rho, k_alpha, k_beta = rates
    position = qpik.PoseTask(
        "base", "body", position_cost=[1, 1, 0], orientation_cost=0, gain=k_rho * PARKING_DT
    )
    position.set_target(qpik.pose([goal[0], goal[1], 0.0]))
    heading = qpik.BaseHeadingTask(
        PLANAR_BASE, bearing_gain=(k_alpha - k_beta) * PARKING_DT, heading_gain=k_beta * PARKING_DT
    )
    heading.set_goal(*goal)
    config = qpik.Configuration(PLANAR_BASE)
    return qpik.solve(config, [position, heading], limits, dt=PARKING_DT, tol=1e-4, max_iters=3000)


def assert_parks(result: qpik.SolveResult, goal: tuple[float, float, float]) -> None:
    """The base ends at rest within 1 cm and 1 degree of ``goal``, and the distance to the goal
    never grows by more than rounding on the way."""
    distance = np.hypot(*(result.trajectory[:, :2] - goal[:2]).T)
    assert np.diff(distance).max() <= 1e-12, "drove away from the goal"
    assert distance[-1] <= 0.01
    assert abs(wrap(result.q[2] - goal[2])) <= np.radians(1.0)
    assert result.converged or np.abs(result.displacements[-1]).max() <= 1e-6, "still moving"


def fastest(result: qpik.SolveResult, limit: str) -> float:
    """The largest speed [rad/s or m/s] the run reaches of the kind that ``limit`` bounds (a
    name of :data:`PARKING_LIMITS`, whose second word is the bound)."""
    if limit.startswith("wheels"):
        base = qpik.DiffDriveBase(PLANAR_BASE, wheel_radius=0.1, track_width=0.5)
        return max(max(map(abs, base.wheel_speeds(q, dq, PARKING_DT))) for q, dq in steps(result))
    dofs = [2] if limit.startswith("yaw") else [0, 1]
    return float(np.abs(result.displacements[:, dofs]).max()) / PARKING_DT


@pytest.mark.parametrize("limit", ["yaw 1 rad/s", "yaw 0.5 rad/s"])
@pytest.mark.parametrize(
    "goal", [(-1.0, 0.5, np.pi / 2), (0.0, 1.0, 0.0), (1.5, -1.0, np.radians(-174.0))]
)
def test_base_parks_when_its_turn_rate_binds(goal: tuple[float, float, float], limit: str) -> None:
    """Issue 18's goals, gains and timestep. With the bearing faded out smoothly inside the
    blend radius, the base came to it off head-on and rested 2-5 mm from the goal, the goal
    abeam and its heading 26-87 degrees off, for ever."""
    result = park(goal, PARKING_LIMITS[limit]())
    assert_parks(result, goal)
    bound = float(limit.split()[1])
    assert fastest(result, limit) == pytest.approx(bound, abs=1e-9), "the turn rate binds"


@pytest.mark.parametrize(
    "rates",
    [ISSUE_RATES, (1.0, 5.0, -4.0), (1.0, 3.5, -2.0), (2.0, 3.0, -1.0)],
    ids=["10,-8 @2.5", "5,-4 @1", "3.5,-2 @1", "3,-1 @2"],
)
@pytest.mark.parametrize("limit", list(PARKING_LIMITS))
def test_base_parks_whatever_limit_binds(limit: str, rates: tuple[float, float, float]) -> None:
    """Goals ahead, behind and beside, every 45 degrees of goal heading, with gains that meet the
    documented rule (the last meets the textbook conditions only, not the head-on rule): each
    limit binds, and the base parks and never drives away. The goal (2, 0, pi), turned
    to face the base, is reached exactly where the approach angle wraps at +-pi: with the
    approach computed from the turning heading, rounding flipped it while the wheel limit held
    the base turning on the spot, and the base turned back and forth 2 m from its goal."""
    bound = float(limit.split()[1])
    binds = 0
    for x, y in [(-1.0, 0.5), (2.0, 0.0), (0.3, -0.2)]:
        for heading in np.radians(np.arange(-180.0, 180.0, 45.0)):
            goal = (x, y, float(heading))
            result = park(goal, PARKING_LIMITS[limit](), rates)
            assert_parks(result, goal)
            assert fastest(result, limit) <= bound + 1e-9
            binds += fastest(result, limit) >= bound - 1e-9
    assert binds >= 12, "the limit binds in most runs"


@settings(max_examples=300, deadline=None)
@given(
    pose=arrays(float, 3, elements=st.floats(-3.0, 3.0)),
    goal=arrays(float, 3, elements=st.floats(-3.0, 3.0)),
    turn=st.floats(-3.0, 3.0),
)
# at the goal, with zeros whose signs the turn changes (-0.0 + 0.0 is 0.0): atan2(±0, -0) is ±pi
@example(pose=np.array([-0.0, -0.0, -0.0]), goal=np.array([-0.0, -0.0, -0.0]), turn=2.0)
@example(pose=np.array([-0.0, -0.0, -0.0]), goal=np.array([-0.0, -0.0, -0.0]), turn=0.0)
def test_polar_approach_does_not_change_as_the_base_turns(
    pose: np.ndarray, goal: np.ndarray, turn: float
) -> None:
    """The approach angle depends on the position alone (and on driving forward or backing up),
    to the last bit, so rounding in a turn cannot carry it across its wrap at +-pi."""
    turned = pose + np.array([0.0, 0.0, turn])
    before, after = qpik.polar_coordinates(pose, goal), qpik.polar_coordinates(turned, goal)
    if before.direction == after.direction:
        assert after.approach == before.approach
    else:
        assert abs(wrap(after.approach - before.approach - np.pi)) <= 1e-12
