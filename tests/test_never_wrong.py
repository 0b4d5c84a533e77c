"""Never silently wrong: foreign objects, malformed custom limits and tasks, hard QPs, threads."""

from __future__ import annotations

import threading
from collections.abc import Callable

import mujoco
import numpy as np
import pytest
from helpers import random_q, solver_params

import qpik
from qpik.limits.limit import Bounds, Equality, Inequality
from qpik.qp import backends
from qpik.qp.backends import daqp as daqp_backend
from qpik.qp.conditioning import QuadraticProgram
from qpik.qp.types import Solution
from qpik.solve import random_configuration
from qpik.tasks.task import Residual

ZERO_DOF = "<mujoco><worldbody><body><geom size='.1'/><site name='ee'/></body></worldbody></mujoco>"


def reach(
    config: qpik.Configuration,
    cost: float = 1.0,
    offset: float = 0.3,
    kind: type[qpik.PoseTask] = qpik.PoseTask,
) -> qpik.PoseTask:
    task = kind("ee", "site", cost, cost)
    target = config.frame_pose("ee")
    target[:3, 3] += offset
    task.set_target(target)
    return task


# Objects from another model


@pytest.mark.parametrize("other", ["planar_2link", "ur5e"])
def test_limits_and_tasks_of_another_model_are_refused_naming_both(
    panda: mujoco.MjModel, other: str
) -> None:
    foreign = qpik.load_robot(other)
    config = qpik.Configuration(panda)
    task = reach(config)
    for tasks, limits in (
        ([task], [qpik.JointPositionLimit(foreign)]),
        ([task], [qpik.JointVelocityLimit(foreign, 1.0)]),
        ([task, qpik.PostureTask(foreign)], []),
    ):
        with pytest.raises(qpik.InvalidParameter, match="another model") as info:
            qpik.step(config, tasks, 0.01, limits=limits)
        assert f"nq={panda.nq}" in str(info.value) and f"nq={foreign.nq}" in str(info.value)
        with pytest.raises(qpik.InvalidParameter, match="another model"):
            qpik.solve(config, tasks, limits=limits, max_iters=3)


def test_a_second_load_of_the_same_robot_is_accepted(panda: mujoco.MjModel) -> None:
    again = qpik.load_robot("panda")
    config = qpik.Configuration(panda)
    limits = [qpik.JointPositionLimit(again), qpik.JointVelocityLimit(again, 1.0)]
    result = qpik.step(config, [reach(config), qpik.PostureTask(again)], 0.01, limits=limits)
    assert np.isfinite(result.dq).all()


def test_a_configuration_of_another_model_keeps_its_joints_inside(panda: mujoco.MjModel) -> None:
    ur5e = qpik.load_robot("ur5e")
    config = qpik.Configuration(ur5e)
    with pytest.raises(qpik.InvalidParameter, match="another model"):
        qpik.step(config, [qpik.PostureTask(ur5e)], 0.01, limits=[qpik.JointPositionLimit(panda)])


# Malformed custom limits and tasks


class Custom(qpik.Limit):
    """A limit returning whatever it is given."""

    def __init__(self, bounds: object = None, equality: object = None, inequality: object = None):
        super().__init__()
        self.given = (bounds, equality, inequality)

    def bounds(self, config: qpik.Configuration, dt: float) -> Bounds | None:
        return self.given[0]  # type: ignore[return-value]

    def equality(self, config: qpik.Configuration, dt: float) -> Equality | None:
        return self.given[1]  # type: ignore[return-value]

    def inequality(self, config: qpik.Configuration, dt: float) -> Inequality | None:
        return self.given[2]  # type: ignore[return-value]


NV = 9  # the Panda's


@pytest.mark.parametrize(
    "limit",
    [
        Custom(bounds=Bounds(slice(0, 2), np.array([np.nan, -1.0]), np.ones(2))),
        Custom(bounds=Bounds(slice(0, 2), -np.ones(3), np.ones(3))),
        Custom(bounds=Bounds(np.array([0, 40]), -np.ones(2), np.ones(2))),
        Custom(bounds=Bounds(slice(0, 1), np.array([0.1]), np.ones(1))),
        Custom(equality=Equality(np.ones((1, NV)), np.array([np.nan]))),
        Custom(equality=Equality(np.ones((1, NV + 3)), np.zeros(1))),
        Custom(equality=Equality(np.ones((2, NV)), np.zeros(1))),
        Custom(inequality=Inequality(np.ones((1, 2)), np.ones(1))),
        Custom(inequality=Inequality(np.full((1, NV), np.inf), np.ones(1))),
        Custom(inequality=Inequality(np.ones((1, NV)), -np.ones(1))),
        Custom(inequality=(np.ones((1, NV)), np.ones(1))),
    ],
)
@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_malformed_custom_limits_raise_a_qpik_error_naming_them(
    panda: mujoco.MjModel, limit: Custom, solver: str
) -> None:
    config = qpik.Configuration(panda)
    with pytest.raises((qpik.InvalidShape, qpik.NonFiniteValue), match="Custom"):
        qpik.step(config, [reach(config)], 0.01, limits=[limit], solver=solver)


class BadTask(qpik.Task):
    def __init__(self, residual: Residual) -> None:
        super().__init__(1.0, 1.0, 1)
        self.given = residual

    def error(self, config: qpik.Configuration) -> np.ndarray:
        return self.given.error

    def jacobian(self, config: qpik.Configuration) -> np.ndarray:
        return self.given.jacobian

    def residual(self, config: qpik.Configuration) -> Residual:
        return self.given


@pytest.mark.parametrize(
    "residual",
    [
        Residual(np.ones((1, NV)), np.array([np.nan]), np.zeros(1)),
        Residual(np.ones((1, NV - 1)), np.zeros(1), np.zeros(1)),
        Residual(np.ones((2, NV)), np.zeros(1), np.zeros(1)),
    ],
)
def test_malformed_custom_task_residuals_raise_a_qpik_error(
    panda: mujoco.MjModel, residual: Residual
) -> None:
    config = qpik.Configuration(panda)
    with pytest.raises((qpik.InvalidShape, qpik.NonFiniteValue), match="BadTask"):
        qpik.step(config, [BadTask(residual)], 0.01)


# Hard QPs: conditioned, verified, retried


def mobile_steps(cost: float, count: int, solver: str = "daqp") -> list[tuple[object, ...]]:
    model = qpik.load_robot("diffdrive_arm")
    base = qpik.DiffDriveBase(model, max_wheel_speed=10.0)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), base]
    rng = np.random.default_rng(0)
    results = []
    for _ in range(count):
        q = random_configuration(model, rng)
        q[:3] = rng.uniform(-2, 2, 3)
        config = qpik.Configuration(model, q)
        task = reach(config, cost, offset=rng.uniform(-0.5, 0.5))
        posture = qpik.PostureTask(model, 1e-3)
        try:
            result = qpik.step(config, [task, posture], 0.01, limits=limits, solver=solver)
        except qpik.NoSolutionFound as error:
            results.append((config, None, error))
            continue
        results.append((config, result, base))
    return results


@pytest.mark.parametrize("solver", solver_params())
def test_large_costs_keep_the_no_slip_and_wheel_rows_or_raise(solver: str) -> None:
    # At pose cost 3e7 daqp used to slip 1.4 cm and overspeed the wheels by 9 rad/s, "optimal".
    for config, result, base in mobile_steps(3e7, 20, solver):
        if result is None:
            continue
        q, dq = config.q, result.dq  # type: ignore[attr-defined]
        velocity = base.velocity(q, dq, 0.01)  # type: ignore[attr-defined]
        assert abs(velocity.lateral * 0.01) <= 1e-9
        wheels = base.wheel_speeds(q, dq, 0.01)  # type: ignore[attr-defined]
        assert max(abs(wheels.left), abs(wheels.right)) <= 10.0 + 1e-6  # [rad/s]


def test_daqp_finds_every_feasible_step_at_large_costs_and_small_damping(
    panda: mujoco.MjModel,
) -> None:
    # Before conditioning daqp refused about 43 % of these steps ("infeasible", "cycling").
    rng = np.random.default_rng(0)
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda, 2.0)]
    for cost, damping in ((1e4, 1e-2), (1.0, 1e-6), (1e8, 1e-8)):
        for _ in range(30):
            config = qpik.Configuration(panda, random_q(panda, rng))
            task = reach(config, cost, offset=rng.uniform(-0.5, 0.5))
            posture = qpik.PostureTask(panda, 1e-3)
            result = qpik.step(config, [task, posture], 0.01, limits=limits, damping=damping)
            assert np.isfinite(result.dq).all()


class PythonPose(qpik.PoseTask):
    """A subclass: its steps take the Python path."""


@pytest.mark.parametrize("cost", [1e16, 1e17, 1e30, 1e100])
def test_every_pose_cost_the_api_accepts_is_solved(panda: mujoco.MjModel, cost: float) -> None:
    # From pose cost 1e16 daqp called every one of these steps infeasible (no motion is
    # feasible): the conditioned variables were 1e16 times the step, beyond its tolerances.
    rng = np.random.default_rng(0)
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda, 2.0)]
    for _ in range(10):
        config = qpik.Configuration(panda, random_q(panda, rng))
        offset = rng.uniform(-0.3, 0.3)
        tasks = [reach(config, cost, offset), qpik.PostureTask(panda, 1e-3)]
        python = [reach(config, cost, offset, PythonPose), tasks[1]]
        compiled = qpik.step(config, tasks, 0.01, limits=limits).dq
        np.testing.assert_allclose(
            qpik.step(config, python, 0.01, limits=limits).dq, compiled, rtol=0.0, atol=1e-9
        )
        if "quadprog" in backends.installed_solvers():  # another backend, to 1e-6
            other = qpik.step(config, python, 0.01, limits=limits, solver="quadprog").dq
            np.testing.assert_allclose(other, compiled, rtol=0.0, atol=1e-6)


def test_a_broken_backend_answer_raises_no_solution_found(
    panda: mujoco.MjModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = qpik.Configuration(panda)

    class Speeds(qpik.JointVelocityLimit):
        """Not a built-in, so the step takes the Python path through daqp's backend."""

    limits = [Speeds(panda, 1.0)]
    honest = daqp_backend.qp_daqp

    def slipping(problem: object, **settings: object) -> Solution:
        solution = honest(problem, **settings)  # type: ignore[arg-type]
        return solution._replace(dq=solution.dq + 0.5)

    monkeypatch.setattr(daqp_backend, "BACKEND", daqp_backend.BACKEND._replace(solve=slipping))
    with pytest.raises(qpik.NoSolutionFound, match="bound broken") as info:
        qpik.step(config, [reach(config)], 0.01, limits=limits)
    assert "retried" in info.value.status


@pytest.mark.parametrize("solver", ["osqp", "clarabel", "proxqp", "quadprog"])
def test_backends_agree_with_daqp_to_1e6_on_hard_steps(panda: mujoco.MjModel, solver: str) -> None:
    # Before, clarabel's steps were up to 4.9e-6 off daqp's here (small costs and damping).
    if solver not in backends.installed_solvers():
        pytest.skip(f"{solver} is not installed")
    rng = np.random.default_rng(1)
    for _ in range(150):
        cost = 10.0 ** rng.uniform(-3, 6)
        config = qpik.Configuration(panda, random_configuration(panda, rng))
        task = reach(config, cost, 0.0)
        target = config.frame_pose("ee")
        target[:3, 3] += rng.uniform(-0.8, 0.8, 3)
        task.set_target(target)
        limits = [
            qpik.JointPositionLimit(panda),
            qpik.JointVelocityLimit(panda, rng.uniform(0.1, 3)),
        ]
        tasks = [task, qpik.PostureTask(panda, 1e-3)]
        damping = 10.0 ** rng.uniform(-6, -1)
        reference = qpik.step(config, tasks, 0.01, limits=limits, damping=damping).dq
        try:
            dq = qpik.step(config, tasks, 0.01, limits=limits, damping=damping, solver=solver).dq
        except qpik.NoSolutionFound:
            continue  # a refusal is allowed, a wrong step is not
        np.testing.assert_allclose(dq, reference, rtol=0.0, atol=1e-6)


# Threads


def in_threads(work: Callable[[int], None], count: int) -> None:
    """``work(k)`` for each ``k < count``, each in its own thread, all at once; when all ended."""
    threads = [threading.Thread(target=work, args=(k,)) for k in range(count)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()


def test_a_pose_task_shared_by_threads_gives_each_its_own_step(panda: mujoco.MjModel) -> None:
    task = qpik.PoseTask("ee")
    task.set_target(qpik.Configuration(panda).frame_pose("ee"))
    rng = np.random.default_rng(0)
    configs = [qpik.Configuration(panda, random_q(panda, rng)) for _ in range(4)]
    expected = [qpik.step(c, [task], 0.01).dq for c in configs]
    wrong = []

    def work(k: int) -> None:
        for _ in range(1500):
            if not np.array_equal(qpik.step(configs[k], [task], 0.01).dq, expected[k]):
                wrong.append(k)

    in_threads(work, 4)
    assert not wrong


def test_a_collision_limit_shared_by_threads_gives_each_its_own_rows() -> None:
    humanoid = qpik.load_robot("humanoid")
    limit = qpik.CollisionAvoidanceLimit(
        humanoid,
        [(["left_hand", "left_forearm", "right_hand"], ["head", "chest", "torso", "floor"])],
        minimum_distance=0.02,
        detection_distance=2.0,  # every pair gets its rows
    )
    rng = np.random.default_rng(1)
    configs = [qpik.Configuration(humanoid, random_q(humanoid, rng)) for _ in range(4)]
    steps = [rng.normal(scale=0.1, size=humanoid.nv) for _ in configs]

    def measure(k: int) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
        rows = limit.inequality(configs[k], 0.01)
        assert rows is not None
        return rows.matrix, rows.vector, limit.violation(configs[k].q, steps[k], 0.01)

    expected = [measure(k) for k in range(4)]
    wrong = []

    def work(k: int) -> None:
        for _ in range(200):
            matrix, vector, violation = measure(k)
            if not (
                np.array_equal(matrix, expected[k][0])
                and np.array_equal(vector, expected[k][1])
                and violation == expected[k][2]
            ):
                wrong.append(k)

    in_threads(work, 4)
    assert not wrong


# Smaller: bounds to the ulp, zero degrees of freedom, wrong argument types


def test_a_step_to_the_range_end_never_rounds_past_it(panda: mujoco.MjModel) -> None:
    high = panda.jnt_range[0, 1]
    rng = np.random.default_rng(0)
    limit = qpik.JointPositionLimit(panda)
    tried = 0
    while tried < 20:
        q0 = rng.uniform(-high, high)
        if q0 + (high - q0) <= high:
            continue  # only the configurations where the difference rounds up
        tried += 1
        config = qpik.Configuration(panda)
        q = config.q
        q[0] = q0
        config.update(q)
        posture = qpik.PostureTask(panda, 1.0)
        target = q.copy()
        target[0] = high + 1.0
        posture.set_target(target)
        config.integrate(qpik.step(config, [posture], 0.01, limits=[limit], damping=0.0).dq)
        assert config.q[0] <= high


@pytest.mark.parametrize("solver", solver_params())
def test_a_model_without_degrees_of_freedom_steps_by_nothing(solver: str) -> None:
    model = mujoco.MjModel.from_xml_string(ZERO_DOF)
    config = qpik.Configuration(model)
    task = qpik.PoseTask("ee")
    task.set_target(np.eye(4) @ np.diag([1.0, 1.0, 1.0, 1.0]) + np.eye(4) * 0)
    assert qpik.step(config, [task], 0.01, solver=solver).dq.shape == (0,)
    result = qpik.solve(config, [task], solver=solver, max_iters=3)
    assert result.displacements.shape == (0, 0) or result.displacements.shape[1] == 0


def test_a_configuration_of_the_wrong_type_raises_a_qpik_error() -> None:
    with pytest.raises(qpik.InvalidParameter, match="Configuration"):
        qpik.step("panda", [qpik.PoseTask("ee")], 0.01)  # type: ignore[arg-type]
    with pytest.raises(qpik.InvalidParameter, match="Configuration"):
        qpik.solve(None, [qpik.PoseTask("ee")])  # type: ignore[arg-type]


def test_arguments_of_the_wrong_type_raise_qpik_errors(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = reach(config)
    with pytest.raises(qpik.InvalidParameter, match="method"):
        qpik.step(config, [task], 0.01, method=["qp"])  # type: ignore[arg-type]
    with pytest.raises(qpik.InvalidParameter, match="seed"):
        qpik.solve(config, [task], seed="x", max_iters=2)  # type: ignore[arg-type]


def test_conditioning_keeps_the_objective_the_feasible_set_and_the_minimizer(
    panda: mujoco.MjModel,
) -> None:
    from qpik.qp.conditioning import condition

    rng = np.random.default_rng(4)
    config = qpik.Configuration(panda, random_q(panda, rng))
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda, 1.0)]
    tasks = [reach(config, 10.0), qpik.PostureTask(panda, 1e-3)]
    problem = qpik.step(config, tasks, 0.01, limits=limits).problem
    rows = Inequality(rng.normal(size=(2, panda.nv)), np.array([0.01, 0.02]))
    program = QuadraticProgram(
        problem.hessian, problem.linear, problem.lower, problem.upper, None, rows
    )
    scaled, scaling = condition(program)
    np.testing.assert_allclose(scaled.hessian.diagonal(), 1.0)
    x = rng.normal(size=panda.nv)
    dq = scaling.columns * x
    value = 0.5 * dq @ program.hessian @ dq + program.linear @ dq
    scaled_value = 0.5 * x @ scaled.hessian @ x + scaled.linear @ x
    np.testing.assert_allclose(scaled_value, value, rtol=1e-12)
    np.testing.assert_allclose(
        scaled.inequality.matrix @ x - scaled.inequality.vector,
        scaling.inequality_rows * (rows.matrix @ dq - rows.vector),
        rtol=1e-12,
    )
    direct = daqp_backend.qp_daqp(program).dq
    np.testing.assert_allclose(scaling.columns * daqp_backend.qp_daqp(scaled).dq, direct, atol=1e-9)


def test_conditioning_clips_each_columns_scale_and_divides_the_objective() -> None:
    from qpik.qp.conditioning import COLUMN_SCALES, condition

    rng = np.random.default_rng(5)
    # curvatures of a pose cost of 1e16, of 1, of round-off, and none
    jacobian = rng.uniform(0.5, 1.0, (4, 4)) @ np.diag([1e16, 1.0, 1e-16, 0.0])
    hessian = jacobian.T @ jacobian
    rows = Inequality(rng.normal(size=(2, 4)), np.array([0.01, 0.02]))
    program = QuadraticProgram(hessian, rng.normal(size=4), -np.ones(4), np.ones(4), None, rows)
    scaled, scaling = condition(program)
    expected = np.clip(1.0 / np.sqrt(hessian.diagonal()[:3]), *COLUMN_SCALES)
    np.testing.assert_array_equal(scaling.columns, [*expected, COLUMN_SCALES[1]])
    assert scaling.columns[0] == COLUMN_SCALES[0] and scaling.columns[2] == COLUMN_SCALES[1]
    assert scaled.hessian.diagonal().max() == pytest.approx(1.0, rel=1e-15)
    x = rng.normal(size=4)
    dq = scaling.columns * x
    value = 0.5 * dq @ hessian @ dq + program.linear @ dq
    scaled_value = 0.5 * x @ scaled.hessian @ x + scaled.linear @ x
    np.testing.assert_allclose(scaled_value * scaling.objective, value, rtol=1e-12)
    np.testing.assert_allclose(scaled.upper * scaling.columns, program.upper, rtol=1e-15)
    np.testing.assert_allclose(
        scaled.inequality.matrix @ x - scaled.inequality.vector,
        scaling.inequality_rows * (rows.matrix @ dq - rows.vector),
        rtol=1e-12,
    )
