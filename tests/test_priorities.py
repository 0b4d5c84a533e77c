"""Strict task priorities: levels solved lexicographically, within the limits; the null-space
baseline; one level is today's weighted step."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
import pytest
from helpers import HUMANOID_STEPS, random_q, scenario_run, solver_params

import qpik
from qpik.experiments.scenario import Scenario
from qpik.qp.backends import backend
from qpik.qp.driver import qp
from qpik.qp.hierarchy import (
    MARGIN,
    free_basis,
    level_problem,
    reduced_problem,
    strict_qp,
)
from qpik.qp.problem import Problem, build_problem
from qpik.qp.types import Solution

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


BACKENDS = [p for p in solver_params() if p.values[0] in ("quadprog", "clarabel")]
DAMPINGS = pytest.mark.parametrize("undamped", [False, True], ids=["scenario_damping", "damping_0"])


def level_objective(level: Problem, dq: np.ndarray) -> float:
    r"""A level problem's objective :math:`\tfrac12\|A \Delta q - b\|^2 + \tfrac12 \lambda^2
    \|\Delta q\|^2` (in :math:`z` below the top, where :math:`\lambda` is a block of rows)."""
    residual = level.jacobian @ dq - level.target
    return 0.5 * float(residual @ residual) + 0.5 * level.damping**2 * float(dq @ dq)


def multipliers_and_violation(level: Problem, solution: Solution) -> tuple[float, float]:
    r""":math:`\|\mu\|_1` of ``solution``'s multipliers (the bounds' from stationarity), and how
    far it breaks the level's bounds and rows."""
    dq = solution.dq
    multipliers = [
        level.bound_multipliers(dq, solution.equality_multipliers, solution.inequality_multipliers)
    ]
    broken = [level.lower - dq, dq - level.upper, np.zeros(1)]
    for rows, values in (
        (level.equality, solution.equality_multipliers),
        (level.inequality, solution.inequality_multipliers),
    ):
        if rows is not None and values is not None:
            multipliers.append(values)
            gap = rows.matrix @ dq - rows.vector
            broken.append(np.abs(gap) if rows is level.equality else gap)
    return float(np.abs(np.concatenate(multipliers)).sum()), float(np.concatenate(broken).max())


def optimum_reach(level: Problem, solution: Solution) -> float:
    r"""How far a level's optimum can lie below ``solution``'s objective, or a correct answer
    above it: :math:`\|\mu\|_1 (v + t) + 10^{-12} |f| + \tfrac12 m t^2`, with :math:`\mu`
    and :math:`v` from :func:`multipliers_and_violation` (breaking rows by :math:`v` lowers the
    objective by at most :math:`\|\mu\|_1 v`), :math:`t` daqp's primal tolerance (a row moved
    by :math:`t` moves the optimum by :math:`\mu t`), and for rounding :math:`10^{-12}` of the
    objective and the objective of residuals :math:`t` in each of the level's :math:`m` rows."""
    multipliers, violation = multipliers_and_violation(level, solution)
    primal = backend("daqp").options["primal_tol"]
    rounding = (
        1e-12 * abs(level_objective(level, solution.dq)) + 0.5 * level.target.size * primal**2
    )
    return multipliers * (violation + primal) + rounding


def exact_level(problem: Problem, k: int, dq: np.ndarray) -> tuple[Problem, np.ndarray]:
    """Level ``k``'s problem around ``dq``: the levels above held through it, the bounds without
    :data:`MARGIN`; and ``dq`` in its variables."""
    rows = problem.levels[k]
    if k == 0:
        return level_problem(problem, rows), dq
    basis = free_basis(problem, np.concatenate(problem.levels[:k]))
    return reduced_problem(problem, rows, dq, basis, margin=0.0).problem, np.zeros(basis.shape[1])


def daqps_levels(problem: Problem) -> list[tuple[Problem, Solution]]:
    """The level problems of ``problem``'s strict step on the Python path, with daqp's answers."""
    levels = []

    def solve(level: Problem) -> Solution:
        solution = qp(level, "daqp", backend("daqp").level_options)
        levels.append((level, solution))
        return solution

    strict_qp(problem, solve)
    return levels


def along_the_humanoid_run(
    undamped: bool,
) -> Iterator[tuple[Scenario, qpik.Configuration, float]]:
    """``tasks/humanoid_feet_first.toml`` at each configuration of its run's first
    :data:`HUMANOID_STEPS` steps, with the damping to step at: the scenario's, or 0."""
    scenario, trajectory = scenario_run("humanoid_feet_first", HUMANOID_STEPS)
    damping = 0.0 if undamped else scenario.damping
    config = scenario.configuration()
    for q in trajectory[:-1]:
        config.update(q)
        yield scenario, config, damping


class LevelCheck(NamedTuple):
    r"""A level problem, a step in its variables, and how far clips into the bounds can have moved
    that step's objective: the level's gradient there (its 1-norm) and how many clips there were.

    Attributes:
        level: The level problem.
        ours: The step to check, in the level's variables.
        gradient: :math:`\|\nabla f\|_1` at the step (in :math:`\Delta q`).
        clips: How many clips of up to :data:`MARGIN` moved it.
    """

    level: Problem
    ours: np.ndarray
    gradient: float = 0.0
    clips: int = 0


def assert_as_good_as(checks: list[LevelCheck], solver: str) -> None:
    r"""Each step's objective is ``solver``'s optimum of its level, to :func:`optimum_reach`
    and :math:`(2 \|\nabla f\|_1 + \|\mu\|_1)` MARGIN a clip: a clip moves :math:`f` by up to
    :math:`\|\nabla f\|_1` MARGIN, and the margin that let the step go that far relaxes the rows
    the optimum rests on, which is worth up to :math:`\|\mu\|_1` MARGIN. The levels the backend
    refuses (quadprog a singular one, clarabel a sliver) are left out, at most a fifth."""
    compared = 0
    for level, ours, gradient, clips in checks:
        try:
            theirs = qp(level, solver, backend(solver).level_options)
        except qpik.NoSolutionFound:
            continue
        multipliers, _ = multipliers_and_violation(level, theirs)
        reach = (2 * gradient + multipliers) * clips * MARGIN + optimum_reach(level, theirs)
        assert level_objective(level, ours) <= level_objective(level, theirs.dq) + reach
        compared += 1
    assert compared >= 0.8 * len(checks), "most of the levels must be compared"


@DAMPINGS
@pytest.mark.parametrize("solver", BACKENDS)
def test_daqp_solves_each_level_as_well_as_every_backend(undamped: bool, solver: str) -> None:
    """On the level problems of ``tasks/humanoid_feet_first.toml``'s strict steps, at its
    damping and at damping 0, daqp's objective is the backend's to :func:`optimum_reach`. With
    daqp's proximal iterations (which the levels with fewer rows than freedom need at damping 0)
    stopping at its default stationarity of 1e-6, the feet's residual reached 1.8e-7 where the
    backends' stay below 3e-14."""
    checks = []
    for scenario, config, damping in along_the_humanoid_run(undamped):
        problem, _ = build_problem(config, scenario.tasks, scenario.limits, scenario.dt, damping)
        checks += [LevelCheck(level, ours.dq) for level, ours in daqps_levels(problem)]
    assert_as_good_as(checks, solver)


@DAMPINGS
@pytest.mark.parametrize("solver", BACKENDS)
def test_each_level_of_a_compiled_strict_step_is_as_good_as_every_backends_optimum(
    undamped: bool, solver: str
) -> None:
    """Level k of the compiled step on :func:`exact_level`, against the backend's optimum there:
    the step comes from problems with :data:`MARGIN`, clipped into the bounds at level k and at
    each below. Every level at damping 0; with damping the last only, as a level above counts
    its own step's damping term, which the step does not keep."""
    checks = []
    for scenario, config, damping in along_the_humanoid_run(undamped):
        step = qpik.step(config, scenario.tasks, scenario.dt, scenario.limits, damping=damping)
        problem, dq = step.problem, step.dq
        last = len(problem.levels) - 1
        for k in range(last + 1) if undamped else [last]:
            a, b = problem.jacobian[problem.levels[k]], problem.target[problem.levels[k]]
            gradient = a.T @ (a @ dq - b) + (problem.damping**2 * dq if k == last else 0.0)
            level, ours = exact_level(problem, k, dq)
            checks.append(LevelCheck(level, ours, float(np.abs(gradient).sum()), last - k + 1))
    assert_as_good_as(checks, solver)
