"""Strict task priorities: levels solved lexicographically, within the limits; the null-space
baseline; one level is today's weighted step."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import random_q, solver_params

import qpik
from qpik.hierarchy import free_basis
from qpik.methods import qp
from qpik.problem import build_problem

TASKS = Path(__file__).parent.parent / "tasks"


def position_task(frame: str, kind: str, target: np.ndarray, priority: int) -> qpik.PoseTask:
    task = qpik.PoseTask(frame, kind, orientation_cost=0.0, gain=0.5, priority=priority)
    pose = np.eye(4)
    pose[:3, 3] = target
    task.set_target(pose)
    return task


def hand_over_elbow(
    model: mujoco.MjModel, rng: np.random.Generator, levels: tuple[int, int, int] = (0, 1, 2)
) -> tuple[qpik.Configuration, list[qpik.Task]]:
    """A random start, the hand toward a point near it, the elbow pulled far away: a conflict."""
    config = qpik.Configuration(model, random_q(model, rng, margin=0.1))
    hand = config.frame_pose("ee", "site")[:3, 3] + rng.uniform(-0.1, 0.1, 3)
    elbow = config.frame_pose("link4", "body")[:3, 3] + rng.uniform(-0.4, 0.4, 3)
    posture = qpik.PostureTask(model, cost=1e-2, priority=levels[2])
    posture.set_target(random_q(model, rng))
    tasks = [
        position_task("ee", "site", hand, levels[0]),
        position_task("link4", "body", elbow, levels[1]),
        posture,
    ]
    return config, tasks


def residual(problem: qpik.Problem, rows: np.ndarray, dq: np.ndarray) -> float:
    """The linearized weighted residual of ``rows`` at ``dq``."""
    return float(np.linalg.norm(problem.jacobian[rows] @ dq - problem.target[rows]))


def limits_of(model: mujoco.MjModel) -> list[qpik.Limit]:
    return [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]


def test_levels_are_solved_lexicographically(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(0)
    worse_weighted = 0
    for _ in range(20):
        config, tasks = hand_over_elbow(panda, rng)
        for limits in ((), limits_of(panda)):
            strict = qpik.step(config, tasks, dt=0.01, limits=limits)
            problem = strict.problem
            top, lower = problem.levels[0], problem.levels[1]
            alone = qpik.step(config, tasks[:1], dt=0.01, limits=limits).dq
            two = qpik.step(config, tasks[:2], dt=0.01, limits=limits).dq
            # The top level is never worse for the levels below it.
            assert (
                residual(problem, top, strict.dq)
                <= (1 + 1e-6) * residual(problem, top, alone) + 1e-12
            )
            # The second level does better than with the top level's step.
            assert (
                residual(problem, lower, two)
                <= (1 + 1e-6) * residual(problem, lower, alone) + 1e-12
            )
            weighted = qpik.step(config, [t.at_priority(0) for t in tasks], dt=0.01, limits=limits)
            # Weighted, the elbow pulls the hand off: a real conflict.
            if residual(problem, top, weighted.dq) > residual(problem, top, strict.dq) + 1e-3:
                worse_weighted += 1
    assert worse_weighted >= 25, "weighting must trade the top level away in the conflicts"


def test_one_level_is_the_weighted_step(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(1)
    for _ in range(10):
        config, tasks = hand_over_elbow(panda, rng, levels=(3, 3, 3))
        at_zero = [task.at_priority(0) for task in tasks]
        limits = limits_of(panda)
        result = qpik.step(config, tasks, dt=0.01, limits=limits)
        assert result.problem.levels == ()
        today = qp(build_problem(config, at_zero, limits, 0.01, 1e-2)[0])
        np.testing.assert_allclose(result.dq, today.dq, rtol=0.0, atol=1e-12)


def test_each_level_is_the_damped_least_squares_its_docstring_states(panda: mujoco.MjModel) -> None:
    """Without limits, level k is Δq_{k-1} + Z z with z the damped least squares in Z."""
    rng = np.random.default_rng(2)
    damping = 0.05
    for _ in range(10):
        config, tasks = hand_over_elbow(panda, rng)
        problem = qpik.step(config, tasks, dt=0.01, damping=damping).problem
        a, b = problem.jacobian, problem.target
        top = problem.levels[0]
        dq = np.linalg.solve(a[top].T @ a[top] + damping**2 * np.eye(7), a[top].T @ b[top])
        for k in (1, 2):
            rows, basis = problem.levels[k], free_basis(problem, np.concatenate(problem.levels[:k]))
            image = a[rows] @ basis
            gram = image.T @ image + damping**2 * np.eye(basis.shape[1])
            z = np.linalg.solve(
                gram, image.T @ (b[rows] - a[rows] @ dq) - damping**2 * basis.T @ dq
            )
            dq = dq + basis @ z
        strict = qpik.step(config, tasks, dt=0.01, damping=damping).dq
        np.testing.assert_allclose(strict, dq, atol=1e-9)


@pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # starts outside on purpose
def test_levels_stay_bounded_at_a_singularity(panda: mujoco.MjModel) -> None:
    """At a singular top level (the hand asked along a direction it cannot move), each level's
    step is bounded by the damping: |Δq_1| <= |b_1| / (2λ), and
    |Δq_2|² <= |Δq_1|² + |A_2 Δq_1 − b_2|² / λ² (Δq_1 is feasible for level 2)."""
    config = qpik.Configuration(panda, np.zeros(7))  # stretched straight up: singular
    hand = config.frame_pose("ee", "site")[:3, 3] + [0.0, 0.0, 0.05]  # further up: out of reach
    posture = qpik.PostureTask(panda, 1e-1, priority=1)
    posture.set_target(np.full(7, 0.5))
    tasks = [position_task("ee", "site", hand, 0), posture]
    for damping in (1e-1, 1e-2, 1e-3):
        result = qpik.step(config, tasks, dt=0.01, damping=damping)
        first = qpik.step(config, tasks[:1], dt=0.01, damping=damping).dq
        problem = result.problem
        top, lower = problem.levels
        assert np.linalg.norm(first) <= np.linalg.norm(problem.target[top]) / (2 * damping) * (
            1 + 1e-9
        )
        bound = first @ first + residual(problem, lower, first) ** 2 / damping**2
        assert result.dq @ result.dq <= bound * (1 + 1e-9)
        assert residual(problem, top, result.dq) == pytest.approx(
            residual(problem, top, first), rel=1e-6
        )


def test_an_unmeetable_top_level_is_met_in_the_least_squares_sense(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(3)
    config = qpik.Configuration(panda, random_q(panda, rng, margin=0.1))
    hand = config.frame_pose("ee", "site")[:3, 3]
    conflicting = [
        position_task("ee", "site", hand + np.array([0.2, 0.0, 0.0]), 0),
        position_task("ee", "site", hand - np.array([0.2, 0.0, 0.0]), 0),
        position_task("link4", "body", hand + np.array([0.0, 0.3, 0.0]), 1),
    ]
    limits = limits_of(panda)
    result = qpik.step(config, conflicting, dt=0.01, limits=limits)
    alone = qpik.step(config, conflicting[:2], dt=0.01, limits=limits)
    top = result.problem.levels[0]
    assert residual(result.problem, top, result.dq) == pytest.approx(
        residual(result.problem, top, alone.dq), rel=1e-6
    )


def test_feet_stay_planted_under_strict_priorities_and_slide_when_weighted() -> None:
    comparison = qpik.compare(TASKS / "quad_panda_feet_first.toml", ["strict", "weighted"])
    strict, weighted = comparison.rows
    assert strict.measures["top end [m]"] <= 1e-3
    assert strict.measures["top max [m]"] <= 5e-3
    assert weighted.measures["top max [m]"] > 1e-2


def test_the_humanoid_scenario_holds_its_feet_strict_and_drags_them_weighted() -> None:
    comparison = qpik.compare(TASKS / "humanoid_feet_first.toml", ["strict", "weighted"])
    strict, weighted = comparison.rows
    assert strict.measures["top max [m]"] <= 1e-3
    assert weighted.measures["top max [m]"] > 1e-2


def test_the_arm_scenario_keeps_the_hand_and_trades_the_elbow() -> None:
    comparison = qpik.compare(TASKS / "panda_hand_over_elbow.toml", ["strict", "weighted"])
    strict, weighted = comparison.rows
    assert strict.measures["top end [m]"] <= 1e-3
    assert weighted.measures["top end [m]"] > 1e-2


@pytest.mark.parametrize("solver", solver_params())
def test_every_backend_gives_the_same_strict_step(panda: mujoco.MjModel, solver: str) -> None:
    rng = np.random.default_rng(4)
    limits = limits_of(panda)
    bound = 0
    for _ in range(10):
        config, tasks = hand_over_elbow(panda, rng)
        reference = qpik.step(config, tasks, dt=0.01, limits=limits, solver="daqp")
        result = qpik.step(config, tasks, dt=0.01, limits=limits, solver=solver)
        np.testing.assert_allclose(result.dq, reference.dq, atol=5e-6)
        bound += bool(reference.active)
    assert bound >= 5, "the limited problems must actually bind"


@pytest.fixture(scope="module")
def feet_first() -> tuple[qpik.experiments.scenario.Scenario, np.ndarray]:
    """The floating-base scenario and daqp's run of it: saturated speed limits pin directions of
    its levels to slivers a few 1e-9 wide (``benchmarks/strict_backends.py``)."""
    scenario = qpik.experiments.scenario.load_scenario(TASKS / "quad_panda_feet_first.toml")
    return scenario, qpik.compare(scenario, ["strict"]).runs[0].trajectory


OSQP_STALLS = pytest.mark.xfail(
    raises=qpik.NoSolutionFound,
    strict=True,
    reason="osqp reaches its iteration limit on levels pinned to slivers",
)


@pytest.mark.parametrize(
    "solver",
    [
        pytest.param(
            p.values[0], marks=[*p.marks, *([OSQP_STALLS] if p.values[0] == "osqp" else [])]
        )
        for p in solver_params()
    ],
)
def test_every_backend_gives_daqps_strict_steps_on_the_floating_base(
    feet_first: tuple[qpik.experiments.scenario.Scenario, np.ndarray], solver: str
) -> None:
    scenario, trajectory = feet_first
    config = scenario.configuration()
    for q in trajectory[:-1:10]:
        config.update(q)
        arguments = (config, scenario.tasks, scenario.dt, scenario.limits)
        reference = qpik.step(*arguments, damping=scenario.damping, solver="daqp")
        result = qpik.step(*arguments, damping=scenario.damping, solver=solver)
        np.testing.assert_allclose(result.dq, reference.dq, rtol=0.0, atol=5e-6)


def test_binding_limits_are_those_of_the_last_level(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(5)
    for _ in range(5):
        config, tasks = hand_over_elbow(panda, rng)
        result = qpik.step(config, tasks, dt=0.01, limits=limits_of(panda))
        for active in result.active:
            dof = panda.joint(active.label).dofadr[0]
            bound = result.problem.upper if active.side == "upper" else result.problem.lower
            assert result.dq[dof] == pytest.approx(bound[dof], abs=1e-9)
            assert (active.multiplier > 0) == (active.side == "upper")


def test_nullspace_is_the_projection_formula(panda: mujoco.MjModel) -> None:
    """J1⁺ e1 + N1 (J2 N1)⁺ (e2 − J2 J1⁺ e1) for two levels, undamped; DLS for one level."""
    rng = np.random.default_rng(6)
    for _ in range(10):
        config, tasks = hand_over_elbow(panda, rng)
        two = tasks[:2]
        result = qpik.step(config, two, dt=0.01, damping=0.0, method="nullspace")
        problem = result.problem
        (j1, e1), (j2, e2) = ((problem.jacobian[r], problem.target[r]) for r in problem.levels)
        first = np.linalg.pinv(j1) @ e1
        projector = np.eye(7) - np.linalg.pinv(j1) @ j1
        expected = first + projector @ np.linalg.pinv(j2 @ projector) @ (e2 - j2 @ first)
        np.testing.assert_allclose(result.dq, expected, atol=1e-9)
        assert result.limits_ignored
        flat = [task.at_priority(0) for task in tasks]
        for method in ("nullspace", "dls"):
            np.testing.assert_allclose(
                qpik.step(config, flat, dt=0.01, damping=0.05, method=method).dq,
                qpik.step(config, flat, dt=0.01, damping=0.05, method="dls").dq,
                atol=1e-10,
            )


def test_strict_qp_without_limits_is_the_damped_nullspace_step(panda: mujoco.MjModel) -> None:
    """Without limits each level's damped least squares in Z is (A_k N)⁺_λ: the same step."""
    rng = np.random.default_rng(7)
    for _ in range(10):
        config, tasks = hand_over_elbow(panda, rng)
        for damping in (0.05, 1e-3):
            strict = qpik.step(config, tasks, dt=0.01, damping=damping).dq
            projection = qpik.step(config, tasks, dt=0.01, damping=damping, method="nullspace").dq
            np.testing.assert_allclose(strict, projection, atol=1e-9)


def test_scenarios_read_priorities_and_compare_names_its_rows() -> None:
    scenario = qpik.experiments.scenario.load_scenario(TASKS / "quad_panda_feet_first.toml")
    assert [task.priority for task in scenario.tasks] == [0, 0, 1, 2]
    with pytest.raises(qpik.InvalidParameter, match="strict, weighted"):
        qpik.compare(scenario, ["stric"])


def test_at_priority_copies_and_checks() -> None:
    task = qpik.PoseTask("ee", priority=2)
    assert task.at_priority(0).priority == 0 and task.priority == 2
    with pytest.raises(qpik.InvalidParameter, match="priority must be an int >= 0"):
        task.at_priority(-1)


def test_a_top_level_that_takes_every_freedom_leaves_the_rest_nothing(
    panda: mujoco.MjModel,
) -> None:
    rng = np.random.default_rng(8)
    config, (hand, elbow, posture) = hand_over_elbow(panda, rng, levels=(1, 2, 0))
    limits = limits_of(panda)
    result = qpik.step(config, [hand, elbow, posture], dt=0.01, limits=limits)
    alone = qpik.step(config, [posture], dt=0.01, limits=limits)
    np.testing.assert_allclose(result.dq, alone.dq, atol=1e-12)
    assert [str(a) for a in result.active] == [str(a) for a in alone.active]


def test_fixed_degrees_of_freedom_stay_fixed_in_every_level(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(9)
    speeds = {f"joint{i}": 1.0 for i in range(1, 8)} | {"joint4": 0.0}
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda, speeds)]
    for _ in range(5):
        config, tasks = hand_over_elbow(panda, rng)
        result = qpik.step(config, tasks, dt=0.01, limits=limits)
        alone = qpik.step(config, tasks[:1], dt=0.01, limits=limits)
        assert result.dq[3] == 0.0
        top = result.problem.levels[0]
        assert (
            residual(result.problem, top, result.dq)
            <= (1 + 1e-6) * residual(result.problem, top, alone.dq) + 1e-12
        )


@pytest.mark.parametrize("strict", [True, False])
def test_humanoid_feet_first_hold_under_an_unreachable_hand(strict: bool) -> None:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    feet = []
    for site in ("left_foot", "right_foot"):
        foot = qpik.PoseTask(site, "site", gain=1.0, priority=0)
        foot.set_target_from_configuration(config)
        feet.append(foot)
    start = [config.frame_pose(foot.frame)[:3, 3] for foot in feet]
    hand = position_task("right_hand", "site", np.array([1.5, -0.5, 1.2]), 1 if strict else 0)
    posture = qpik.PostureTask(model, cost=1e-2, priority=2 if strict else 0)
    hinges = [model.joint(j).name for j in range(1, model.njnt)]  # joint 0 is the free "root"
    speeds = {**dict.fromkeys(hinges, 4.0), "root": (0.5, 2.0)}  # [rad/s], base [m/s, rad/s]
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model, speeds)]
    worst = 0.0
    for _ in range(100):
        config.integrate(qpik.step(config, [*feet, hand, posture], 0.01, limits).dq)
        moved = [config.frame_pose(f.frame)[:3, 3] - p for f, p in zip(feet, start, strict=True)]
        worst = max(worst, *(float(np.linalg.norm(m)) for m in moved))
    if strict:
        assert worst <= 5e-3 and float(np.linalg.norm(moved[0])) <= 1e-3
        assert float(np.linalg.norm(moved[1])) <= 1e-3
    else:
        assert worst > 1e-2, "weighted, the reach drags the feet"
