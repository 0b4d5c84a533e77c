"""Tunable tasks: cost, gain, priority and lm_damping set on a live task, on both paths."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from test_compiled import assert_same_step, assert_same_strict_step

import qpik
from qpik import compiled
from qpik.exceptions import InvalidParameter, InvalidShape, NonFiniteValue
from qpik.qp.closed_form import dls
from qpik.qp.problem import build_problem


def frame(model: mujoco.MjModel) -> str:
    found = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ee") >= 0
    return "ee" if found else "attachment_site"


def tasks_for(model: mujoco.MjModel, cost: float, gain: float) -> list[qpik.Task]:
    config = qpik.Configuration(model)
    pose = qpik.PoseTask(frame(model), "site", position_cost=cost, gain=gain)
    target = config.frame_pose(frame(model), "site")
    target[:3, 3] += 0.1
    pose.set_target(target)
    posture = qpik.PostureTask(model, cost=1e-2)
    posture.set_target(config.q)
    return [pose, posture]


def test_a_cost_changed_every_step_steps_as_fresh_tasks_with_that_cost(
    panda: mujoco.MjModel,
) -> None:
    tuned_config, fresh_config = qpik.Configuration(panda), qpik.Configuration(panda)
    tuned = tasks_for(panda, 1.0, 1.0)
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda, 1.0)]
    for k in range(8):
        cost, gain = 0.5 + 0.25 * k, 1.0 - 0.1 * k
        tuned[0].cost = np.r_[cost, cost, cost, 1.0, 1.0, 1.0]
        tuned[0].gain = gain
        fresh = tasks_for(panda, cost, gain)
        plan = compiled.plan_for(tuned_config, tuned, limits)
        result = assert_same_step(tuned_config, tuned, limits)  # compiled ≡ reference
        assert compiled.plan_for(tuned_config, tuned, limits) is plan  # not rebuilt
        other = qpik.step(fresh_config, fresh, 0.01, limits, damping=1e-2)
        np.testing.assert_allclose(result.dq, other.dq, rtol=0, atol=1e-12)
        tuned_config.integrate(result.dq)
        fresh_config.integrate(other.dq)


def test_the_plan_is_kept_while_the_rows_of_nonzero_cost_are(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    tasks = tasks_for(panda, 1.0, 1.0)
    qpik.step(config, tasks, 0.01)
    plan = compiled.plan_for(config, tasks, [])
    tasks[0].cost = 3.0
    tasks[0].gain = 0.5
    tasks[0].lm_damping = 0.1
    tasks[1].cost = 1e-3
    assert compiled.plan_for(config, tasks, []) is plan
    assert_same_step(config, tasks, [])
    tasks[0].orientation_cost = 0.0  # three rows fewer: sizes change
    rebuilt = compiled.plan_for(config, tasks, [])
    assert rebuilt is not plan and rebuilt is not None
    assert rebuilt.layout.rows == 3 + panda.nv
    assert_same_step(config, tasks, [])
    tasks[1].priority = 1  # levels change
    assert compiled.plan_for(config, tasks, []) is not rebuilt
    assert_same_strict_step(config, tasks, [])


def test_a_cost_row_made_free_also_frees_the_goal(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = tasks_for(panda, 1.0, 1.0)[0]
    task.position_cost = [1.0, 1.0, 0.0]
    assert task.has_position and task.goal_error(config)[0] == pytest.approx(np.hypot(0.1, 0.1))
    task.position_cost = 0.0
    assert not task.has_position


@pytest.mark.parametrize(
    ("name", "value", "error"),
    [
        ("cost", -1.0, InvalidParameter),
        ("cost", np.nan, NonFiniteValue),
        ("cost", [1.0, 2.0], InvalidShape),
        ("position_cost", [1.0, -1.0, 0.0], InvalidParameter),
        ("orientation_cost", [1.0], InvalidShape),
        ("gain", 0.0, InvalidParameter),
        ("gain", np.nan, NonFiniteValue),
        ("priority", -1, InvalidParameter),
        ("priority", 1.5, InvalidParameter),
        ("lm_damping", -1e-3, InvalidParameter),
        ("lm_damping", np.inf, NonFiniteValue),
    ],
)
def test_setters_check_as_the_constructor_does(
    panda: mujoco.MjModel, name: str, value: object, error: type[Exception]
) -> None:
    task = tasks_for(panda, 1.0, 1.0)[0]
    before = task.kernel_tuning()
    with pytest.raises(error, match=name):
        setattr(task, name, value)
    assert task.kernel_tuning() is before  # nothing changed
    assert not task.cost.flags.writeable


def test_a_scalar_cost_task_takes_only_a_scalar(panda: mujoco.MjModel) -> None:
    task = qpik.KineticEnergyTask(panda, 0.1)
    with pytest.raises(InvalidParameter, match="cost must be a scalar"):
        task.cost = np.arange(panda.nv)
    task.cost = 0.2
    np.testing.assert_array_equal(task.cost, np.full(panda.nv, 0.2))


def lm_step(config: qpik.Configuration, task: qpik.Task, damping: float) -> np.ndarray:
    """Jᵀ(JJᵀ + (λ² + μ)I)⁻¹(g e), μ = lm_damping ‖W g e‖², for W = I."""
    jacobian, error = task.jacobian(config), task.gain * task.error(config)
    mu = task.lm_damping * float(error @ error)
    gram = jacobian @ jacobian.T + (damping**2 + mu) * np.eye(len(error))
    return jacobian.T @ np.linalg.solve(gram, error)


@pytest.mark.parametrize("name", ["panda", "ur5e"])
def test_lm_damping_step_is_the_damped_least_squares_step_of_lambda_squared_plus_mu(
    name: str,
) -> None:
    model = qpik.load_robot(name)
    config = qpik.Configuration(model)
    task = tasks_for(model, 1.0, 0.7)[0]
    task.lm_damping = 0.5
    for damping in (1e-2, 0.0):
        expected = lm_step(config, task, damping)
        undamped = lm_step(config, tasks_for(model, 1.0, 0.7)[0], damping)
        assert np.linalg.norm(expected - undamped) > 1e-4  # the term is not negligible here
        result = assert_same_step(config, [task], [], damping=damping)  # compiled ≡ reference
        np.testing.assert_allclose(result.dq, expected, rtol=0, atol=1e-12)
        problem, _ = build_problem(config, [task], [], 0.01, damping)
        np.testing.assert_allclose(dls(problem), expected, rtol=0, atol=1e-12)  # method="dls"
        dls_result = qpik.step(config, [task], 0.01, damping=damping, method="dls")
        np.testing.assert_allclose(dls_result.dq, expected, rtol=0, atol=1e-12)


def test_lm_damping_with_levels_is_the_larger_damping_of_every_level(
    panda: mujoco.MjModel,
) -> None:
    """With priorities the tasks' μ add to the one λ² that every level's QP carries: the
    levels step equals the plain levels step at λ' = √(λ² + Σ μ_i)."""
    config = qpik.Configuration(panda)
    tasks = tasks_for(panda, 1.0, 1.0)
    tasks[1].priority = 1
    tasks[0].lm_damping = 0.3
    tasks[1].lm_damping = 0.2
    problem, _ = build_problem(config, tasks, [], 0.01, 1e-2)
    b = [task.residual(config).target for task in tasks]
    mu = 0.3 * float(b[0] @ b[0]) + 0.2 * float(b[1] @ b[1])
    assert problem.damping == pytest.approx(np.sqrt(1e-4 + mu), rel=1e-15)
    result = assert_same_strict_step(config, tasks, [])
    for task in tasks:
        task.lm_damping = 0.0
    plain = qpik.step(config, tasks, 0.01, damping=float(np.sqrt(1e-4 + mu)))
    np.testing.assert_allclose(result.dq, plain.dq, rtol=0, atol=1e-12)


def test_a_base_headings_gain_scales_both_rates_of_its_law() -> None:
    model = qpik.load_robot("diffdrive_arm")
    task = qpik.BaseHeadingTask(model, bearing_gain=0.09, heading_gain=-0.04)
    task.gain = 0.1
    assert task.bearing_gain == pytest.approx(0.18) and task.heading_gain == pytest.approx(-0.08)
    assert task.bearing_gain + task.heading_gain == pytest.approx(task.gain)
