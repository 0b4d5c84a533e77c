"""The compiled core gives the Python reference's steps, errors and solves, to 1e-12."""

from __future__ import annotations

import copy
import gc
import inspect
import pickle
import re
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
import pytest
from helpers import TASKS, scenario_run
from test_equality import FOUR_BAR, HAND, TWO_ARMS, random_two_arms_q

import qpik
from qpik import compiled
from qpik._util.validate import LARGEST
from qpik.experiments.scenario import load_scenario
from qpik.kernels import KERNELS, RowLabels
from qpik.qp import driver
from qpik.qp.backends import backend
from qpik.qp.backends import daqp as daqp_backend
from qpik.qp.conditioning import COLUMN_SCALES
from qpik.qp.damping import resolve_damping
from qpik.qp.hierarchy import MARGIN, RANK_TOLERANCE
from qpik.qp.problem import Problem, build_problem
from qpik.qp.verification import FEASIBILITY_TOLERANCE
from qpik.se3 import ORTHONORMAL_TOLERANCE
from qpik.solve import STALL_FACTOR, STALL_ITERS, random_configuration
from qpik.step import BOUND_TOLERANCE, binding, step_options, step_with

pytestmark = pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # near the ends

TOL = 1e-12
ROBOT_FRAMES = {
    "panda": [("ee", "site"), ("link5", "body")],
    "ur5e": [("ee", "site"), ("wrist_2_link", "body")],
    "quad_panda": [("arm1_ee", "site"), ("arm3_ee", "site"), ("torso", "body")],
    "diffdrive_arm": [("ee", "site"), ("base", "body")],
}


class PythonPose(qpik.PoseTask):
    """A subclass: the compiled path leaves it, and whatever holds it, to Python."""


def test_the_core_is_built_and_loads() -> None:
    assert compiled.AVAILABLE, compiled.REASON
    assert compiled._core.MUJOCO_HEADER_VERSION == mujoco.mj_version()


def test_the_cores_constants_are_the_python_paths() -> None:
    """Each constant that src/ shares with the Python path is exported by the core, once, and
    equals its Python twin; a new one must join this table."""
    twins = {
        "LARGEST": LARGEST,
        "ORTHONORMAL_TOLERANCE": ORTHONORMAL_TOLERANCE,
        "PRIMAL_TOLERANCE": backend("daqp").options["primal_tol"],
        "LEVEL_PROX_STATIONARITY": backend("daqp").level_options["eta_prox"],
        "WELL_SCALED": driver.WELL_SCALED,
        "COLUMN_SCALES": COLUMN_SCALES,
        "MARGIN": MARGIN,
        "RANK_TOLERANCE": RANK_TOLERANCE,
        "FEASIBILITY_TOLERANCE": FEASIBILITY_TOLERANCE,
        "UNCONSTRAINED_PIVOT": daqp_backend.UNCONSTRAINED_PIVOT,
        "UNCONSTRAINED_SPREAD": daqp_backend.UNCONSTRAINED_SPREAD,
        "STALL_ITERS": STALL_ITERS,
        "STALL_FACTOR": STALL_FACTOR,
        "BOUND_TOLERANCE": BOUND_TOLERANCE,
    }
    own = {"MUJOCO_HEADER_VERSION", "NON_FINITE", "TASK_KERNELS", "LIMIT_KERNELS"}  # no twin
    exported = {name for name in dir(compiled._core) if name.isupper()} - own
    assert exported == set(twins)
    for name, value in twins.items():
        assert getattr(compiled._core, name) == value, name
        assert type(getattr(compiled._core, name)) is type(value), name


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled core is not available")
def test_the_committed_stub_is_what_stubgen_writes_for_the_built_core(tmp_path: Path) -> None:
    """qpik/_core.pyi is generated: after a change to src/module.cpp, regenerate it with
    ``python -m nanobind.stubgen -q -m qpik._core -o qpik/_core.pyi``."""
    stubgen = pytest.importorskip("nanobind.stubgen", reason="nanobind is not installed")
    written = tmp_path / "_core.pyi"
    stubgen.main(["-q", "-m", "qpik._core", "-o", str(written)])
    committed = Path(qpik.__file__).with_name("_core.pyi")
    assert written.read_text() == committed.read_text(), "regenerate qpik/_core.pyi"


def test_a_core_built_against_another_mujoco_is_refused_with_a_reinstall_hint() -> None:
    class Extension:
        MUJOCO_HEADER_VERSION = 3001002

    reason = compiled.unusable(Extension(), mujoco.mj_version())
    assert reason is not None and "built against MuJoCo 3001002" in reason
    assert "pip install -e . --force-reinstall --no-deps" in reason
    assert compiled.unusable(compiled._core, mujoco.mj_version()) is None
    if compiled.AVAILABLE:
        compiled.require()
    else:
        with pytest.raises(qpik.CompiledCoreUnavailable, match="reinstall qpik"):
            compiled.require()


def test_integrate_in_the_core_equals_mujocos(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(2)
    config = qpik.Configuration(panda)
    q = config.q
    for _ in range(5):
        dq = rng.uniform(-0.3, 0.3, panda.nv)
        config.integrate(dq)  # the core's, for a float array
        mujoco.mj_integratePos(panda, q, dq, 1.0)
        np.testing.assert_array_equal(config.q, q)
        np.testing.assert_array_equal(
            config.frame_pose("ee"), qpik.Configuration(panda, q).frame_pose("ee")
        )
    for bad, error in [
        (np.full(panda.nv, np.nan), qpik.NonFiniteValue),
        (np.zeros(3), qpik.InvalidShape),
    ]:
        with pytest.raises(error):
            config.integrate(bad)
    np.testing.assert_array_equal(config.q, q)


def reference(
    config: qpik.Configuration,
    tasks: list[qpik.Task],
    limits: list[qpik.Limit],
    dt: float,
    damping: object,
) -> tuple[np.ndarray, tuple[np.ndarray, ...], Problem]:
    problem, errors = build_problem(config, tasks, limits, dt, resolve_damping(damping))
    return driver.qp(problem, "daqp").dq, errors, problem


def assert_same_step(
    config: qpik.Configuration,
    tasks: list[qpik.Task],
    limits: list[qpik.Limit],
    dt: float = 0.01,
    damping: object = 1e-2,
    conditioned: bool = False,
) -> qpik.StepResult:
    """The step, its errors and its problem equal the reference's to 1e-12; ``conditioned``
    allows the step itself the rounding of a backward-stable solve, κ(H) ε of it (the problems
    must still agree to 1e-12)."""
    assert compiled.plan_for(config, tasks, limits) is not None, "must take the compiled path"
    result = qpik.step(config, tasks, dt, limits, damping=damping)  # type: ignore[arg-type]
    dq, errors, problem = reference(config, tasks, limits, dt, damping)
    python = step_with(config, tasks, limits, step_options(dt, damping, "qp", "daqp", None))
    assert sorted(map(str, result.active)) == sorted(map(str, python.active))
    scale = max(1.0, float(np.abs(dq).max()))  # 1e-12 of the step, or absolute below 1
    if conditioned:
        scale *= max(1.0, float(np.linalg.cond(problem.hessian)) * np.finfo(float).eps / TOL)
    np.testing.assert_allclose(result.dq, dq, rtol=0, atol=TOL * scale)
    for ours, theirs in zip(result.task_errors, errors, strict=True):
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=TOL)
    assert_same_problem(result.problem, problem, config.model.nv)
    return result


def assert_same_problem(ours_problem: Problem, problem: Problem, nv: int) -> None:
    """The compiled step's problem is the reference's, to 1e-12."""
    for name in ("jacobian", "target", "lower", "upper"):
        np.testing.assert_allclose(
            getattr(ours_problem, name), getattr(problem, name), rtol=0, atol=TOL, err_msg=name
        )
    assert ours_problem.damping == pytest.approx(problem.damping, abs=TOL)
    for ours_box, box in zip(ours_problem.bounds, problem.bounds, strict=True):
        assert (ours_box is None) == (box is None)
        if box is not None:
            np.testing.assert_array_equal(ours_box.dofs, np.arange(nv)[box.dofs])
            np.testing.assert_allclose(ours_box.lower, box.lower, rtol=0, atol=TOL)
            np.testing.assert_allclose(ours_box.upper, box.upper, rtol=0, atol=TOL)
    for kind in ("equality", "inequality"):
        ours_rows, rows = getattr(ours_problem, kind), getattr(problem, kind)
        assert (ours_rows is None) == (rows is None), kind
        if rows is not None:
            np.testing.assert_allclose(ours_rows.matrix, rows.matrix, rtol=0, atol=TOL)
            np.testing.assert_allclose(ours_rows.vector, rows.vector, rtol=0, atol=TOL)
    assert len(ours_problem.levels) == len(problem.levels)
    for ours_level, level in zip(ours_problem.levels, problem.levels, strict=True):
        np.testing.assert_array_equal(ours_level, level)


def near_pose(
    config: qpik.Configuration,
    frame: str,
    kind: str,
    rng: np.random.Generator,
    scale: float = 0.3,
) -> np.ndarray:
    """The frame's pose in a configuration up to ``scale`` [rad, m] per joint from the current
    one: a target a control loop would chase (a far one makes the undamped directions of H
    ill-conditioned enough that BLAS's summation order shows beyond 1e-12)."""
    model = config.model
    q = config.q
    mujoco.mj_integratePos(model, q, rng.uniform(-scale, scale, model.nv), 1.0)
    nearby = qpik.Configuration(model, q)
    return nearby.frame_pose(frame, kind)  # type: ignore[arg-type]


def random_tasks(
    config: qpik.Configuration, frames: list[tuple[str, str]], rng: np.random.Generator
) -> list[qpik.Task]:
    model = config.model
    tasks: list[qpik.Task] = []
    for index, (frame, kind) in enumerate(frames):
        orientation = [0.0, [0.5, 0.0, 2.0], rng.uniform(0.1, 2.0)][index % 3]
        task = qpik.PoseTask(
            frame,
            kind,  # type: ignore[arg-type]
            position_cost=rng.uniform(0.1, 2.0, 3) if index else 1.0,
            orientation_cost=orientation,  # type: ignore[arg-type]
            gain=rng.uniform(0.1, 1.0),
        )
        task.set_target(near_pose(config, frame, kind, rng))
        tasks.append(task)
    cost = rng.uniform(0.0, 0.1, model.nv)
    cost[rng.integers(model.nv)] = 0.0  # a dropped row
    for joint in np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE):
        cost[model.jnt_dofadr[joint] : model.jnt_dofadr[joint] + 6] = 0.0  # the default
    posture = qpik.PostureTask(model, cost=cost, gain=rng.uniform(0.1, 1.0))
    posture.set_target(random_configuration(model, rng))
    tasks.append(posture)
    return tasks


def base_heading(model: mujoco.MjModel, rng: np.random.Generator, index: int) -> qpik.Task:
    heading = qpik.BaseHeadingTask(model, cost=rng.uniform(0.5, 2.0), blend_radius=0.3)
    if index % 3 == 2:
        heading.set_heading(rng.uniform(-np.pi, np.pi))
    else:
        scale = 0.2 if index % 3 else 3.0  # inside and beyond the blend radius
        heading.set_goal(*rng.uniform(-scale, scale, 2), rng.uniform(-np.pi, np.pi))
    return heading


LIMITS: dict[str, Callable[[mujoco.MjModel], list[qpik.Limit]]] = {
    "none": lambda model: [],
    "loose": lambda model: [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model, 10.0)],
    "binding": lambda model: [
        qpik.JointPositionLimit(model, gain=0.3),
        qpik.JointVelocityLimit(model, 0.5),
    ],
}


@pytest.mark.parametrize("limits", list(LIMITS))
@pytest.mark.parametrize("robot", list(ROBOT_FRAMES))
def test_compiled_step_equals_the_reference(robot: str, limits: str) -> None:
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(zlib.crc32(f"{robot} {limits}".encode()))  # not hash(): salted
    config = qpik.Configuration(model)
    binding = 0
    for index in range(12):
        config.update(random_configuration(model, rng))
        tasks = random_tasks(config, ROBOT_FRAMES[robot], rng)
        chosen = LIMITS[limits](model)
        if robot == "diffdrive_arm":
            tasks.append(base_heading(model, rng, index))
            speed = None if index % 2 else rng.uniform(0.5, 5.0)
            chosen.append(qpik.DiffDriveBase(model, max_wheel_speed=speed))
        damping = "adaptive" if index % 4 == 3 else rng.uniform(1e-3, 0.1)
        result = assert_same_step(config, tasks, chosen, damping=damping, conditioned=True)
        binding += bool(result.active)
    if limits == "binding":
        assert binding >= 6, "most of these steps must push against a bound"


CONDITIONED_TOL = 1e-9
"""How close the compiled step comes to the reference's where both condition the QP (its
Hessian's diagonal outside :data:`qpik.qp.driver.WELL_SCALED`), relative to the step (or absolute
below 1): the two give DAQP the same conditioned QP but for the rounding of :math:`H`, and DAQP
meets its constraints to its primal tolerance, 1e-12, in variables up to
``qpik.qp.conditioning.COLUMN_SCALES[1]`` = 1e3 times coarser than the step."""


@pytest.mark.parametrize("robot", ["panda", "ur5e", "humanoid"])
def test_ill_scaled_steps_are_conditioned_as_in_python(robot: str) -> None:
    # Pose cost 1e6 over posture cost 1e-3 spreads H's diagonal over 1e-4 .. 1e13 (cond(H) up to
    # 1e19): the core solved such QPs as they were while Python conditioned them, and on the
    # humanoid the two steps differed by up to 0.02 (the width of a speed bound).
    model = qpik.load_robot(robot)
    frame = "right_hand" if robot == "humanoid" else "ee"
    rng = np.random.default_rng(zlib.crc32(f"ill-scaled {robot}".encode()))
    config = qpik.Configuration(model)
    limits: list[qpik.Limit] = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model, 1.0)]
    for _ in range(10):
        q = random_configuration(model, rng)
        if robot == "humanoid":
            q[3:7] = [1.0, 0.0, 0.0, 0.0]
        config.update(q)
        task = qpik.PoseTask(frame, "site", 1e6, 1e6)
        task.set_target(near_pose(config, frame, "site", rng, 0.5))
        tasks: list[qpik.Task] = [task, qpik.PostureTask(model, 1e-3)]
        assert compiled.plan_for(config, tasks, limits) is not None
        ours = qpik.step(config, tasks, 0.01, limits)
        assert isinstance(ours.computed, compiled.CompiledStep), "the core must answer it"
        python = step_with(config, tasks, limits, step_options(0.01, 1e-2, "qp", "daqp", None))
        assert python.problem.hessian.diagonal().max() > driver.WELL_SCALED[1]
        assert sorted(map(str, ours.active)) == sorted(map(str, python.active))
        scale = max(1.0, float(np.abs(python.dq).max()))
        np.testing.assert_allclose(ours.dq, python.dq, rtol=0, atol=CONDITIONED_TOL * scale)


@pytest.mark.parametrize("levels", [False, True])
@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_python_answers_every_undamped_step_the_core_answers(robot: str, levels: bool) -> None:
    # At damping 0 a position-only task leaves H singular, the Panda's flange with H_jj ~ 1e-33:
    # Python scaled that DOF by 1e16 and refused, as breaking a bound by 1e-8 to 5e3, steps the
    # core answered (93 of 200 on the Panda, 12 of 30 with levels). The minimizer is not unique
    # here, A dq is: ½‖A (dq − dq*)‖² <= f(dq) − f* for this convex f, so a gap of 5e-13 leaves
    # it 1e-6.
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(zlib.crc32(f"undamped {robot} {levels}".encode()))
    config = qpik.Configuration(model)
    for _ in range(20):
        config.update(random_configuration(model, rng))
        target = near_pose(config, "ee", "site", rng, 0.5)
        position = qpik.PoseTask("ee", "site", 1.0, 0.0)
        position.set_target(target)
        tasks: list[qpik.Task] = [position]
        if levels:
            orientation = qpik.PoseTask("ee", "site", 0.0, 1.0, priority=1)
            orientation.set_target(target)
            tasks.append(orientation)
        speed = rng.uniform(0.2, 3.0)
        limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model, speed)]
        assert compiled.plan_for(config, tasks, limits) is not None
        ours = qpik.step(config, tasks, 0.01, limits, damping=0.0)
        assert isinstance(ours.computed, compiled.CompiledStep), "the core must answer it"
        python = step_with(config, tasks, limits, step_options(0.01, 0.0, "qp", "daqp", None))
        jacobian = python.problem.jacobian
        motion = jacobian @ python.dq
        scale = max(1.0, float(np.abs(motion).max()))
        np.testing.assert_allclose(jacobian @ ours.dq, motion, rtol=0, atol=1e-6 * scale)


def test_fixed_dofs_and_joints_outside_their_ranges(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(3)
    config = qpik.Configuration(panda)
    for _ in range(10):
        q = random_configuration(panda, rng)
        q[:2] = panda.jnt_range[:2, 1] + [0.0, 0.05]  # at and past the upper end
        config.update(q)
        tasks = random_tasks(config, ROBOT_FRAMES["panda"], rng)
        stopped = qpik.JointVelocityLimit(panda, {"joint3": 0.0, "joint5": 0.0})
        assert_same_step(config, tasks, [qpik.JointPositionLimit(panda), stopped])
    all_stopped = qpik.JointVelocityLimit(panda, 0.0)
    result = assert_same_step(config, tasks, [all_stopped])
    np.testing.assert_array_equal(result.dq, 0.0)


def test_every_frame_kind(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    rng = np.random.default_rng(5)
    geom = next(panda.geom(i).name for i in range(panda.ngeom) if panda.geom(i).name)
    for frame, kind in [("ee", "site"), ("hand", "body"), (geom, "geom")]:
        task = qpik.PoseTask(frame, kind)  # type: ignore[arg-type]
        task.set_target(near_pose(config, frame, kind, rng))
        assert_same_step(config, [task], [qpik.JointPositionLimit(panda)])


def test_multipliers_balance_the_gradient(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(7)
    config = qpik.Configuration(panda, random_configuration(panda, rng))
    tasks = random_tasks(config, ROBOT_FRAMES["panda"], rng)
    limits = LIMITS["binding"](panda)
    step = compiled.compiled_step(config, tasks, limits, 0.01, 1e-2)
    assert step is not None and step.exitflag >= 1
    problem = step.problem
    gradient = problem.hessian @ step.dq + problem.linear
    np.testing.assert_allclose(gradient + step.multipliers, 0.0, atol=1e-8)
    assert np.abs(step.multipliers).max() > 1e-6, "some bound binds"
    model = qpik.load_robot("diffdrive_arm")
    config = qpik.Configuration(model)
    base = qpik.PoseTask("base", "body", orientation_cost=0.0)
    target = config.frame_pose("base", "body")
    target[:3, 3] += [0.3, 0.5, 0.0]  # partly sideways: the no-slip row binds, and the wheels
    base.set_target(target)
    limits = [qpik.DiffDriveBase(model, max_wheel_speed=2.0), qpik.JointVelocityLimit(model)]
    step = compiled.compiled_step(config, [base], limits, 0.01, 1e-2)
    assert step is not None
    problem = step.problem
    assert problem.equality is not None and problem.inequality is not None
    rows = np.vstack([problem.equality.matrix, problem.inequality.matrix])
    bounds, multipliers = step.multipliers[: model.nv], step.multipliers[model.nv :]
    gradient = problem.hessian @ step.dq + problem.linear
    np.testing.assert_allclose(gradient + bounds + rows.T @ multipliers, 0.0, atol=1e-8)
    assert np.abs(multipliers).max() > 1e-3


def test_old_results_stay_valid(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    target = config.frame_pose("ee", "site")
    target[:3, 3] += 0.1
    task.set_target(target)
    first = qpik.step(config, [task], 0.01)
    kept = (first.dq.copy(), first.problem.jacobian.copy())
    config.integrate(first.dq)
    qpik.step(config, [task], 0.01)
    np.testing.assert_array_equal(first.dq, kept[0])
    np.testing.assert_array_equal(first.problem.jacobian, kept[1])


def test_a_new_target_between_steps_is_seen(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task, posture = qpik.PoseTask("ee"), qpik.PostureTask(panda)
    rng = np.random.default_rng(11)
    for _ in range(5):
        task.set_target(near_pose(config, "ee", "site", rng))
        posture.set_target(random_configuration(panda, rng))
        # κ(H) ~ 1.7e4 and steps ~ 0.9: H's rounding alone (numpy's AᵀA or the core's) moves
        # daqp's answer by up to 1.5e-12 here, so the step agrees to κ(H) ε of it.
        limits: list[qpik.Limit] = [qpik.JointPositionLimit(panda)]
        result = assert_same_step(config, [task, posture], limits, conditioned=True)
        config.integrate(result.dq)


def test_a_new_heading_goal_between_steps_is_seen() -> None:
    model = qpik.load_robot("diffdrive_arm")
    config = qpik.Configuration(model)
    heading = qpik.BaseHeadingTask(model)
    base = qpik.DiffDriveBase(model, max_wheel_speed=3.0)
    for goal in [(1.0, 0.5, 0.2), (-1.0, 0.2, 1.0)]:
        heading.set_goal(*goal)
        assert_same_step(config, [heading], [base])
    heading.set_heading(0.7)
    assert_same_step(config, [heading], [base])
    base.max_wheel_speed = 1.0  # a public setting: the plan is rebuilt
    assert_same_step(config, [heading], [base])


def test_the_plan_follows_the_task_and_limit_lists(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task, posture = qpik.PoseTask("ee"), qpik.PostureTask(panda)
    task.set_target_from_configuration(config)
    limits: list[qpik.Limit] = [qpik.JointPositionLimit(panda)]
    first = compiled.plan_for(config, [task], limits)
    assert first is not None and compiled.plan_for(config, [task], limits) is first
    second = compiled.plan_for(config, [task, posture], limits)
    assert second is not None and second is not first and len(second.tasks) == 2
    third = compiled.plan_for(config, [task, posture], [])
    assert third is not None and third is not second and not third.limits
    for tasks, chosen in [([task], limits), ([task, posture], limits), ([posture], [])]:
        assert_same_step(config, tasks, chosen)  # type: ignore[arg-type]


def test_other_tasks_limits_and_methods_take_the_python_path(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = PythonPose("ee")
    task.set_target_from_configuration(config)

    class PythonLimit(qpik.JointPositionLimit):
        pass

    plain = qpik.PoseTask("ee")
    plain.set_target_from_configuration(config)
    assert compiled.compiled_step(config, [task], [], 0.01, 1e-2) is None
    assert compiled.compiled_step(config, [plain], [PythonLimit(panda)], 0.01, 1e-2) is None
    assert compiled.compiled_step(config, [plain], [], 0.01, 1e-2, solver="osqp") is None
    assert compiled.compiled_step(config, [plain], [], 0.01, 1e-2, method="dls") is None
    assert compiled.compiled_step(config, [], [], 0.01, 1e-2) is None
    assert compiled.compiled_step(config, [plain], [], 0.01, 1e-2) is not None


class Misglued(qpik.ComTask):
    """A ComTask registered with the "com" kernel whose glue is wrong: its kernel parameters,
    target or kernel name as a test gives them."""

    parameters: ClassVar[dict[str, Any]] = {}
    target: ClassVar[np.ndarray | None] = None

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, Any]:
        return self.parameters

    def kernel_target(self) -> np.ndarray | None:
        return super().kernel_target() if self.target is None else self.target


@pytest.mark.parametrize(
    ("glue", "error", "message"),
    [
        ({"cost": np.ones(3)}, ValueError, "task kernel 'com': parameter 'gain' is missing"),
        ({"cost": np.ones(3), "gain": "x"}, ValueError, "parameter 'gain' must be a number"),
        ({"cost": np.ones(2), "gain": 1.0}, ValueError, "'cost' must hold 3 values, got 2"),
        ({"cost": [1, "a", 2], "gain": 1.0}, ValueError, "'cost' must be a sequence of numbers"),
        ({"cost": np.ones(3), "gain": 1.0, "speed": 2.0}, ValueError, "'speed' is not one the"),
        ({"kernel": "centre"}, ValueError, "no task kernel named 'centre'; the core has '"),
        ({"target": np.zeros(4)}, ValueError, "task 0 (kernel 'com'): a target of 3 values, got 4"),
    ],
)
def test_a_glue_bug_raises_instead_of_stepping_in_python(
    monkeypatch: pytest.MonkeyPatch, glue: dict[str, Any], error: type, message: str
) -> None:
    """Before: the plan's build swallowed every error (except Exception: return None), and the
    step went on in Python, slower and silent."""
    config = qpik.Configuration(qpik.load_robot("panda"))
    kernel = KERNELS[qpik.ComTask]
    good = {"cost": np.ones(3), "gain": 1.0}
    monkeypatch.setitem(KERNELS, Misglued, kernel._replace(name=glue.pop("kernel", kernel.name)))
    monkeypatch.setattr(Misglued, "target", glue.pop("target", None))
    monkeypatch.setattr(Misglued, "parameters", glue or good)
    task = Misglued()
    task.set_target(config.data.subtree_com[0])
    with pytest.raises(error, match=re.escape(message)):
        qpik.step(config, [task], 0.01)


def test_a_limits_labels_must_match_its_kernels_rows(monkeypatch: pytest.MonkeyPatch) -> None:
    model = qpik.load_robot("diffdrive_arm")
    config = qpik.Configuration(model)
    base = qpik.PoseTask("base", "body", orientation_cost=0.0)
    base.set_target_from_configuration(config)

    class Unlabelled(qpik.DiffDriveBase):
        def kernel_labels(self) -> RowLabels:
            return RowLabels(equalities=("no slip",))  # but not its four wheel rows

    monkeypatch.setitem(KERNELS, Unlabelled, KERNELS[qpik.DiffDriveBase])
    with pytest.raises(RuntimeError, match=r"gives \(1, 0\) .* 'diff_drive' \(1, 4\)"):
        qpik.step(config, [base], 0.01, [Unlabelled(model, max_wheel_speed=2.0)])


@pytest.mark.parametrize("path", sorted(TASKS.glob("*.toml")), ids=lambda path: path.stem)
def test_every_bundled_scenario_takes_the_compiled_path(path: Path) -> None:
    scenario = load_scenario(path)
    config = scenario.configuration()
    assert compiled.plan_for(config, scenario.tasks, scenario.limits) is not None
    result = qpik.step(config, scenario.tasks, scenario.dt, scenario.limits)
    assert isinstance(result.computed, compiled.CompiledStep)


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda c, t: qpik.step(c, [t], 0.0), qpik.InvalidParameter, "dt must be > 0"),
        (lambda c, t: qpik.step(c, [t], 1e-12), qpik.InvalidParameter, "dt must be >="),
        (lambda c, t: qpik.step(c, [t], 0.01, damping=-1.0), qpik.InvalidParameter, "damping"),
        (lambda c, t: qpik.step(c, [t], 0.01, damping="x"), qpik.InvalidParameter, "damping"),
        (lambda c, t: qpik.step(c, [t], float("nan")), qpik.NonFiniteValue, "dt must be finite"),
        (lambda c, t: qpik.step(c, [], 0.01), qpik.InvalidParameter, "at least one task"),
        (lambda c, t: qpik.step(c, [t], 0.01, [1]), qpik.InvalidParameter, "limits must hold"),
    ],
)
def test_the_same_errors_for_bad_input(
    panda: mujoco.MjModel, call: Callable[..., object], error: type, message: str
) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    task.set_target_from_configuration(config)
    with pytest.raises(error, match=message):
        call(config, task)


def test_missing_targets_and_frames_raise_as_in_python(panda: mujoco.MjModel) -> None:
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    with pytest.raises(qpik.InvalidTarget, match="PoseTask on site 'ee' has no target"):
        qpik.step(config, [task], 0.01)
    task.set_target_from_configuration(config)
    qpik.step(config, [task], 0.01)
    with pytest.raises(qpik.InvalidFrame, match="no site named 'nope'"):
        qpik.step(config, [task, qpik.PoseTask("nope")], 0.01)
    model = qpik.load_robot("diffdrive_arm")
    with pytest.raises(qpik.InvalidTarget, match="BaseHeadingTask has no goal"):
        qpik.step(qpik.Configuration(model), [qpik.BaseHeadingTask(model)], 0.01)


@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_compiled_solve_equals_the_python_loop(robot: str) -> None:
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(13)
    limits = [qpik.JointPositionLimit(model)]
    for index in range(4):
        goal = qpik.Configuration(model, random_configuration(model, rng))
        task, python = qpik.PoseTask("ee"), PythonPose("ee")
        for t in (task, python):
            t.set_target(goal.frame_pose("ee", "site"))
        seed_q = model.jnt_range.mean(axis=1)
        options = dict(limits=limits, tol=1e-6, max_iters=150, restarts=3, seed=index)
        options.update(max_step=0.5, damping=5e-3 if index % 2 else "adaptive")
        ours = qpik.solve(qpik.Configuration(model, seed_q), [task], **options)  # type: ignore[arg-type]
        theirs = qpik.solve(qpik.Configuration(model, seed_q), [python], **options)  # type: ignore[arg-type]
        assert (ours.attempts, ours.iterations, ours.converged) == (
            theirs.attempts,
            theirs.iterations,
            theirs.converged,
        )
        assert ours.total_iterations == theirs.total_iterations
        np.testing.assert_allclose(ours.trajectory, theirs.trajectory, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.displacements, theirs.displacements, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.error_history, theirs.error_history, rtol=0, atol=1e-9)
        assert len(ours.steps) == ours.iterations
        if ours.iterations:
            np.testing.assert_array_equal(ours.steps[-1].dq, ours.displacements[-1])
            assert ours.steps[0].problem.jacobian.shape == (6, model.nv)


def test_restarts_draw_what_random_configuration_draws(panda: mujoco.MjModel) -> None:
    target = np.eye(4)
    target[:3, 3] = [0.9, 0.0, 0.1]  # at the edge of reach: attempts stall and restart
    results = []
    for task in (qpik.PoseTask("ee"), PythonPose("ee")):
        task.set_target(target)
        config = qpik.Configuration(panda)
        limits = [qpik.JointPositionLimit(panda)]
        results.append(
            qpik.solve(config, [task], limits, tol=1e-9, max_iters=300, restarts=4, seed=4)
        )
    ours, theirs = results
    assert ours.attempts == theirs.attempts > 1
    assert ours.total_iterations == theirs.total_iterations
    np.testing.assert_allclose(ours.trajectory, theirs.trajectory, rtol=0, atol=1e-9)


@pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled core is not available")
def test_the_core_draws_numpys_own_stream_for_every_seed() -> None:
    """The core's restarts draw from numpy's PCG64 through its C interface (next_double, as
    Generator.random() does): np.random.default_rng(seed).random() bit for bit, for seeds of one
    to four 32-bit words and beyond 2**128, and for fresh entropy once captured (SeedSequence(),
    what seed None makes)."""
    fresh = np.random.SeedSequence()
    seeds = [0, 1, 7, 2**32 + 7, 2**64 + 3, 2**127 + 5, 2**128 + 1, 2**300 + 9]
    for seed, same in [*zip(seeds, seeds, strict=True), (fresh, fresh.entropy)]:
        expected = np.random.default_rng(same).random(257)
        assert np.array_equal(compiled._core.uniforms(seed, 257), expected), seed
    assert not np.array_equal(compiled._core.uniforms(None, 8), compiled._core.uniforms(None, 8))


def test_restarts_draw_inside_joint_ranges_edited_in_place(panda: mujoco.MjModel) -> None:
    """Before: the core drew restarts from the ranges it cached at the model's first solve,
    2.2 rad outside the edited ones, and returned such a q; Python drew inside."""
    target = np.eye(4)
    target[:3, 3] = [0.9, 0.0, 0.1]  # out of reach: attempts stall and restart

    def solve(task: qpik.PoseTask) -> tuple[qpik.SolveResult, qpik.JointPositionLimit]:
        task.set_target(target)
        limit = qpik.JointPositionLimit(panda)  # a limit reads the ranges when it is made
        config = qpik.Configuration(panda, np.zeros(panda.nq))
        return qpik.solve(config, [task], [limit], max_iters=200, restarts=3, seed=1), limit

    solve(qpik.PoseTask("ee"))  # the model's restart ranges seen once
    panda.jnt_range[:] = np.clip(panda.jnt_range, -0.1, 0.1)
    (ours, limit), (theirs, _) = solve(qpik.PoseTask("ee")), solve(PythonPose("ee"))
    assert ours.attempts == theirs.attempts > 1
    np.testing.assert_allclose(ours.trajectory, theirs.trajectory, rtol=0, atol=1e-9)
    assert max(limit.range_violation(q) for q in ours.trajectory) == 0.0


class PythonRelative(qpik.RelativePoseTask):
    """A subclass: the compiled path leaves it to Python."""


@pytest.mark.parametrize("relative", [False, True])
@pytest.mark.parametrize("free", ["position", "orientation"])
def test_solve_converges_on_the_axes_a_pose_task_weighs(relative: bool, free: str) -> None:
    """Before: goal_error counted the free axis too, so solve never converged (both paths).
    Now the goal is the norms over the weighed components, in Python as in the core."""
    model = qpik.load_robot("panda")
    start = qpik.Configuration(model)
    move = np.eye(4)  # applied on the left: along world axes (link0's, for the relative task)
    if free == "position":  # far along the free third axis
        costs: tuple[Any, Any] = ([1.0, 1.0, 0.0], 1.0)
        move[:3, 3] = [0.02, -0.01, 0.3]
    else:  # a large turn about the free third axis, a small one about the first
        costs = (1.0, [1.0, 1.0, 0.0])
        move[:3, :3] = rotation([0.0, 0.0, 1.0], 0.8) @ rotation([1.0, 0.0, 0.0], 0.1)
    results = []
    for compiled_path in (True, False):
        task: qpik.PoseTask | qpik.RelativePoseTask
        if relative:
            task = (qpik.RelativePoseTask if compiled_path else PythonRelative)(
                "ee", "site", "link0", "body", *costs
            )
            task.set_target(move @ task.relative_pose(start))
        else:
            task = (qpik.PoseTask if compiled_path else PythonPose)("ee", "site", *costs)
            task.set_target(move @ start.frame_pose("ee"))
        config = qpik.Configuration(model)
        results.append(qpik.solve(config, [task], tol=1e-6, max_iters=100))
        error, weighed = task.error(config), task.cost > 0
        position, orientation = task.goal_error(config)
        assert position == pytest.approx(np.linalg.norm(error[:3][weighed[:3]]), rel=1e-12)
        assert orientation == pytest.approx(np.linalg.norm(error[3:][weighed[3:]]), rel=1e-12)
        assert np.abs(error[~weighed]).max() > 0.05  # the free axis was left alone
    ours, theirs = results
    assert ours.converged and theirs.converged and ours.iterations == theirs.iterations
    np.testing.assert_allclose(ours.error_history, theirs.error_history, rtol=0, atol=1e-12)


def rotation(axis: list[float], angle: float) -> np.ndarray:
    """The rotation by ``angle`` [rad] about the unit ``axis``."""
    return qpik.se3.quaternion_to_rotation([np.cos(angle / 2), *np.sin(angle / 2) * np.array(axis)])


def test_the_cores_pose_checks_are_se3_transforms(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(17)
    config = qpik.Configuration(panda, random_configuration(panda, rng))
    pose = config.frame_pose("ee", "site")
    matrix = qpik.se3.read_only_transform(pose)
    np.testing.assert_array_equal(matrix, qpik.se3.transform(pose))
    assert matrix is not pose and not matrix.flags.writeable
    with pytest.raises(ValueError):
        matrix.flags.writeable = True  # read-only for good, as read_only() makes it
    skewed = pose.copy()
    skewed[0, 1] += 1e-3
    last_row = pose.copy()
    last_row[3, 3] = 2.0
    mirrored = pose.copy()
    mirrored[:3, 0] *= -1.0
    for bad in [skewed, last_row, mirrored, np.full((4, 4), np.nan), np.eye(3)]:
        try:
            qpik.se3.transform(bad, "target")
        except qpik.QpikError as error:
            expected_error = error
        with pytest.raises(type(expected_error)) as raised:
            qpik.se3.read_only_transform(bad, "target")
        assert str(raised.value) == str(expected_error)
    for other in (pose.tolist(), np.asfortranarray(pose), pose.astype(np.float32)):
        matrix = qpik.se3.read_only_transform(other)  # not for the core: se3.transform's way
        np.testing.assert_array_equal(matrix, qpik.se3.transform(other))
        assert not matrix.flags.writeable


def test_a_pose_tasks_error_follows_each_new_target(panda: mujoco.MjModel) -> None:
    # The target's quaternion is derived when the Python path first needs it, once per target.
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee", "site")
    for angle in (0.0, 0.3, -0.7):
        pose = config.frame_pose("ee", "site")
        pose[:3, :3] = pose[:3, :3] @ qpik.se3.quaternion_to_rotation(
            [np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)]
        )
        task.set_target(pose)
        assert np.isclose(np.linalg.norm(task.error(config)[3:]), abs(angle), atol=1e-12)


def test_plans_go_with_their_configurations(panda: mujoco.MjModel) -> None:
    task = qpik.PoseTask("ee")
    task.set_target_from_configuration(qpik.Configuration(panda))
    for _ in range(3):
        config = qpik.Configuration(panda)
        qpik.step(config, [task], 0.01)
        assert config in compiled._PLANS
    del config
    gc.collect()
    qpik.step(qpik.Configuration(panda), [task], 0.01)  # the last one held weakly, too
    gc.collect()
    assert len(compiled._PLANS) <= 1


@pytest.mark.parametrize("levels", [False, True])
@pytest.mark.parametrize("robot", list(ROBOT_FRAMES))
def test_daqp_solves_in_the_plans_arena(robot: str, levels: bool) -> None:
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(19)
    config = qpik.Configuration(model, random_configuration(model, rng))
    tasks = random_tasks(config, ROBOT_FRAMES[robot], rng)
    if levels:  # each level below the top has the bounds as rows: a larger workspace
        tasks = [task.at_priority(index) for index, task in enumerate(tasks)]
    limits = LIMITS["binding"](model)
    if robot == "diffdrive_arm":
        limits.append(qpik.DiffDriveBase(model, max_wheel_speed=2.0))
    for _ in range(30):
        config.integrate(qpik.step(config, tasks, 0.01, limits).dq)
    plan = compiled.plan_for(config, tasks, limits)
    assert plan is not None
    assert plan.core.daqp_heap_allocations() == 0, "DAQP's workspace must fit its arena"


STRICT_TOL = 1e-8
"""How close the compiled strict step comes to the reference's, relative to the step (or
absolute below 1). Each level below the top is solved in a null-space basis of its own, from
Eigen's SVD in the core and LAPACK's in numpy: any orthonormal basis gives the same levels, but
not the same rounding, which bound rows that bind a level nearly dependent amplify, and at
damping 0 the bounds' margin tells apart a level's many minimizers (:mod:`qpik.qp.hierarchy`). Over
``tasks/humanoid_feet_first.toml``'s 300 steps the two parted by up to 5.1e-9 at its damping and
4.9e-9 at damping 0, and the reference from itself with its basis rotated by 1.8e-9 and 4.0e-9."""


def assert_same_strict_step(
    config: qpik.Configuration,
    tasks: list[qpik.Task],
    limits: list[qpik.Limit],
    damping: object = 1e-2,
    dt: float = 0.01,
) -> qpik.StepResult:
    """The compiled step with priority levels is the reference's (to :data:`STRICT_TOL`), its
    problem too (to 1e-12), and so are the limits it names as binding, with their multipliers."""
    assert compiled.plan_for(config, tasks, limits) is not None, "must take the compiled path"
    result = qpik.step(config, tasks, dt, limits, damping=damping)  # type: ignore[arg-type]
    python = step_with(config, tasks, limits, step_options(dt, damping, "qp", "daqp", None))
    assert len(python.problem.levels) > 1
    assert_same_problem(result.problem, python.problem, config.model.nv)
    scale = max(1.0, float(np.abs(python.dq).max()))
    np.testing.assert_allclose(result.dq, python.dq, rtol=0, atol=STRICT_TOL * scale)
    ours = {(a.label, a.side, a.limit): a.multiplier for a in result.active}
    theirs = {(a.label, a.side, a.limit): a.multiplier for a in python.active}
    assert ours.keys() == theirs.keys()
    for key, multiplier in ours.items():
        assert multiplier == pytest.approx(theirs[key], rel=1e-6, abs=1e-9), key
    return result


def with_levels(tasks: list[qpik.Task], rng: np.random.Generator) -> list[qpik.Task]:
    """The tasks at random priority levels, two or three of them."""
    levels = rng.permutation([0, 1, *rng.integers(0, 3, len(tasks) - 2)])
    return [task.at_priority(int(level)) for task, level in zip(tasks, levels, strict=True)]


@pytest.mark.parametrize("limits", list(LIMITS))
@pytest.mark.parametrize("robot", list(ROBOT_FRAMES))
def test_strict_priorities_equal_the_reference(robot: str, limits: str) -> None:
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(zlib.crc32(f"strict {robot} {limits}".encode()))
    config = qpik.Configuration(model)
    binding = 0
    for index in range(8):
        config.update(random_configuration(model, rng))
        tasks = random_tasks(config, ROBOT_FRAMES[robot], rng)
        chosen = LIMITS[limits](model)
        if robot == "diffdrive_arm":  # the no-slip rows: the limits' equality rows in the basis
            tasks.append(base_heading(model, rng, index))
            chosen.append(qpik.DiffDriveBase(model, max_wheel_speed=rng.uniform(0.5, 5.0)))
        damping = "adaptive" if index % 4 == 3 else rng.uniform(1e-3, 0.1)
        result = assert_same_strict_step(config, with_levels(tasks, rng), chosen, damping)
        binding += bool(result.active)
    if limits == "binding":
        assert binding >= 4, "most of these steps must push against a bound"


def test_strict_priorities_with_fixed_dofs_and_a_top_level_that_takes_every_dof(
    panda: mujoco.MjModel,
) -> None:
    rng = np.random.default_rng(31)
    config = qpik.Configuration(panda)
    for _ in range(6):
        q = random_configuration(panda, rng)
        q[:2] = panda.jnt_range[:2, 1] + [0.0, 0.05]  # at and past the upper end
        config.update(q)
        tasks = with_levels(random_tasks(config, ROBOT_FRAMES["panda"], rng), rng)
        stopped = qpik.JointVelocityLimit(panda, {"joint3": 0.0, "joint5": 0.0})
        assert_same_strict_step(config, tasks, [qpik.JointPositionLimit(panda), stopped])
    # A full pose and the elbow at the top hold all seven joints: the posture below gets nothing.
    _, elbow, posture = random_tasks(config, ROBOT_FRAMES["panda"], rng)
    top = qpik.PoseTask("ee", orientation_cost=1.0)
    top.set_target(near_pose(config, "ee", "site", rng))
    tasks = [top, elbow, posture.at_priority(1)]
    result = assert_same_strict_step(config, tasks, LIMITS["loose"](panda))
    alone = qpik.step(config, tasks[:2], 0.01, LIMITS["loose"](panda), damping=1e-2)
    np.testing.assert_allclose(result.dq, alone.dq, rtol=0, atol=1e-12)


def test_compiled_solve_with_priorities_equals_the_python_loop(panda: mujoco.MjModel) -> None:
    rng = np.random.default_rng(41)
    limits = [qpik.JointPositionLimit(panda), qpik.JointVelocityLimit(panda)]
    for index in range(3):
        start = random_configuration(panda, rng)
        goal = qpik.Configuration(panda, random_configuration(panda, rng))
        hand, python = qpik.PoseTask("ee"), PythonPose("ee")
        for task in (hand, python):
            task.set_target(goal.frame_pose("ee", "site"))
        elbow = qpik.PoseTask("link4", "body", orientation_cost=0.0, priority=1)
        elbow.set_target(near_pose(goal, "link4", "body", rng, 0.5))
        options = dict(limits=limits, tol=1e-6, max_iters=100, seed=index)
        ours = qpik.solve(qpik.Configuration(panda, start), [hand, elbow], **options)  # type: ignore[arg-type]
        theirs = qpik.solve(qpik.Configuration(panda, start), [python, elbow], **options)  # type: ignore[arg-type]
        assert (ours.iterations, ours.converged) == (theirs.iterations, theirs.converged)
        np.testing.assert_allclose(ours.trajectory, theirs.trajectory, rtol=0, atol=1e-8)
        assert len(ours.steps[0].problem.levels) == 2


BALLS = """
<mujoco><worldbody>
  <body name="base"><freejoint name="root"/><geom size="0.1"/>
    <body name="upper" pos="0 0 0.2"><joint name="shoulder" type="ball" range="0 40"/>
      <geom size="0.05"/>
      <body name="lower" pos="0 0 0.3"><joint name="elbow" type="hinge" axis="0 1 0"
          range="-2 2"/><geom size="0.04"/>
        <body name="hand" pos="0 0 0.3"><joint name="wrist" type="ball"/><geom size="0.03"/>
          <site name="tip" pos="0.05 0 0.1"/></body></body></body></body>
</worldbody></mujoco>
"""


def whole_body_tasks(
    config: qpik.Configuration,
    rng: np.random.Generator,
    frame: tuple[str, str],
    root: tuple[str, str],
) -> list[qpik.Task]:
    """A RelativePoseTask, a ComTask, a DampingTask and a posture weighing every rotation."""
    model = config.model
    relative = qpik.RelativePoseTask(
        *frame,  # type: ignore[arg-type]
        *root,  # type: ignore[arg-type]
        position_cost=rng.uniform(0.5, 2.0, 3),
        orientation_cost=[0.0, rng.uniform(0.1, 1.0)][int(rng.integers(2))],
        gain=rng.uniform(0.3, 1.0),
    )
    nearby = qpik.Configuration(model, config.q)
    nearby.integrate(rng.uniform(-0.3, 0.3, model.nv))
    relative.set_target(relative.relative_pose(nearby))
    com = qpik.ComTask(cost=[1.0, rng.uniform(0.5, 2.0), 0.0], gain=rng.uniform(0.3, 1.0))
    com.set_target(nearby.data.subtree_com[0])
    posture = qpik.PostureTask(
        model, cost=rng.uniform(0.0, 0.1, model.nv), gain=rng.uniform(0.3, 1.0), free_joints=True
    )
    posture.set_target(nearby.q)
    damping = qpik.DampingTask(model, cost=rng.uniform(0.0, 0.05, model.nv))
    return [relative, com, posture, damping]


@pytest.mark.parametrize("limits", ["none", "binding"])
def test_whole_body_tasks_on_ball_and_free_joints_equal_the_reference(limits: str) -> None:
    model = mujoco.MjModel.from_xml_string(BALLS)
    rng = np.random.default_rng(23 + len(limits))
    config = qpik.Configuration(model)
    binding = 0
    for index in range(12):
        q = random_configuration(model, rng)
        q[3:7] = rng.normal(size=4)
        q[3:7] /= np.linalg.norm(q[3:7])
        config.update(q)
        tasks = whole_body_tasks(config, rng, ("tip", "site"), ("upper", "body"))
        chosen = [qpik.JointVelocityLimit(model, 0.5)] if limits == "binding" else []
        damping = "adaptive" if index % 4 == 3 else rng.uniform(1e-3, 0.1)
        result = assert_same_step(config, tasks, chosen, damping=damping, conditioned=True)
        binding += bool(result.active)
    if limits == "binding":
        assert binding >= 6


def standing_humanoid(
    config: qpik.Configuration, rng: np.random.Generator
) -> tuple[list[qpik.Task], list[qpik.Task]]:
    """The humanoid at a random configuration with its base near upright; its feet held near
    where they are, and :func:`whole_body_tasks` on the right hand and torso."""
    q = random_configuration(config.model, rng)
    q[3:7] = [1.0, *rng.uniform(-0.2, 0.2, 3)]
    q[3:7] /= np.linalg.norm(q[3:7])
    config.update(q)
    feet: list[qpik.Task] = []
    for frame in ("left_foot", "right_foot"):
        foot = qpik.PoseTask(frame, "site", 10.0, 10.0)
        foot.set_target(near_pose(config, frame, "site", rng, 0.05))
        feet.append(foot)
    return feet, whole_body_tasks(config, rng, ("right_hand", "site"), ("torso", "body"))


def slow_humanoid(model: mujoco.MjModel) -> qpik.JointVelocityLimit:
    """Speed limits that bind: the base at 0.5 m/s and 1 rad/s, every hinge at 0.5 rad/s."""
    speeds = {"root": (0.5, 1.0)} | {model.joint(j).name: 0.5 for j in range(1, model.njnt)}
    return qpik.JointVelocityLimit(model, speeds)


@pytest.mark.parametrize("limits", list(LIMITS))
def test_the_humanoid_problem_equals_the_reference(limits: str) -> None:
    model = qpik.load_robot("humanoid")
    rng = np.random.default_rng(29 + len(limits))
    config = qpik.Configuration(model)
    binding = 0
    for index in range(10):
        feet, whole_body = standing_humanoid(config, rng)
        tasks = [*feet, *whole_body]
        chosen = LIMITS[limits](model)
        if limits == "binding":
            chosen[1] = slow_humanoid(model)
        damping = "adaptive" if index % 4 == 3 else rng.uniform(1e-3, 0.1)
        result = assert_same_step(config, tasks, chosen, damping=damping, conditioned=True)
        binding += bool(result.active)
    if limits == "binding":
        assert binding >= 5


def test_strict_priorities_on_the_humanoid_equal_the_reference() -> None:
    model = qpik.load_robot("humanoid")
    rng = np.random.default_rng(37)
    config = qpik.Configuration(model)
    for index in range(6):
        feet, (relative, com, posture, damping) = standing_humanoid(config, rng)
        tasks = [*feet, com.at_priority(1), relative.at_priority(1 + index % 2)]
        tasks += [posture.at_priority(2), damping.at_priority(2)]
        limits = [qpik.JointPositionLimit(model, gain=0.3), slow_humanoid(model)]
        assert_same_strict_step(config, tasks, limits, rng.uniform(1e-3, 0.1))


@pytest.mark.parametrize("undamped", [False, True], ids=["scenario_damping", "damping_0"])
def test_the_humanoid_scenarios_strict_steps_equal_the_reference(undamped: bool) -> None:
    """Along ``tasks/humanoid_feet_first.toml``'s run (300 steps, 37 DOF, three levels, speed
    limits that saturate), at its damping and at damping 0. At damping 0, with daqp's proximal
    iterations (which the levels with fewer rows than freedom need) stopping at its default
    stationarity of 1e-6, the two steps parted by 7.5e-6 at the start and by 0.031 later; with its
    levels' primal tolerance at 1e-10, by up to 2.8e-8."""
    scenario, trajectory = scenario_run("humanoid_feet_first")
    damping = 0.0 if undamped else scenario.damping
    config = scenario.configuration()
    for q in trajectory[:-1]:
        config.update(q)
        assert_same_strict_step(config, scenario.tasks, scenario.limits, damping, scenario.dt)


FOREST = """
<mujoco><worldbody>
  <body name="pillar" pos="0 0 1"><geom size="0.2" mass="50"/><site name="fixed"/></body>
  <body name="arm" pos="0.5 0 0"><joint axis="0 0 1"/><geom size="0.05" pos="0.1 0 0"/>
    <body name="fore" pos="0.3 0 0"><joint axis="0 1 0"/><geom size="0.05"/>
      <site name="elbow" pos="0.1 0.1 0"/>
      <body pos="0.3 0 0"><joint type="ball"/><geom size="0.04" mass="2"/>
        <site name="tip" pos="0.1 0 0"/></body></body></body>
  <body name="crate" pos="-1 0.5 0.3"><freejoint/><geom type="box" size="0.1 0.2 0.1"/>
    <body pos="0 0 0.2"><joint type="slide" axis="0 0 1"/><geom size="0.05"/></body></body>
  <body name="leg" pos="0 -1 0"><joint axis="1 0 0"/><geom size="0.05" pos="0 0 -0.2"/></body>
</worldbody></mujoco>
"""


def test_frame_and_centre_of_mass_rows_on_a_forest_equal_the_reference() -> None:
    """The core's pose rows take only the DOFs that move the frame (none for one on a fixed
    body), and its centre-of-mass rows sum each DOF's subtree: a model of several trees (a
    fixed massive body, a chain, a free body with a child, a lone hinge) checks both against
    Python's mj_jacSite and mj_jacSubtreeCom."""
    model = mujoco.MjModel.from_xml_string(FOREST)
    rng = np.random.default_rng(41)
    config = qpik.Configuration(model)
    for _ in range(6):
        q = random_configuration(model, rng)
        q[3:7] = rng.normal(size=4)
        q[3:7] /= np.linalg.norm(q[3:7])
        config.update(q)
        config.integrate(rng.uniform(-0.3, 0.3, model.nv))
        tasks: list[qpik.Task] = []
        for frame, kind in [
            ("tip", "site"),
            ("elbow", "site"),
            ("crate", "body"),
            ("fixed", "site"),
        ]:
            task = qpik.PoseTask(frame, kind, rng.uniform(0.5, 2.0), rng.uniform(0.5, 2.0))  # type: ignore[arg-type]
            task.set_target(near_pose(config, frame, kind, rng))
            tasks.append(task)
        com = qpik.ComTask(cost=rng.uniform(0.5, 2.0, 3))
        com.set_target(config.data.subtree_com[0] + rng.uniform(-0.05, 0.05, 3))
        posture = qpik.PostureTask(model, cost=1e-2, free_joints=True)
        posture.set_target(config.q)
        square = [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]]
        balance = qpik.ComPolygonLimit(model, polygon=square, margin=1.9)  # rows near the edge
        result = assert_same_step(config, [*tasks, com, posture], [balance], conditioned=True)
        assert result.problem.inequality is not None


def test_com_and_relative_targets_between_steps_are_seen() -> None:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    rng = np.random.default_rng(31)
    com = qpik.ComTask(cost=[1.0, 1.0, 0.0])
    hand = qpik.RelativePoseTask("right_hand", "site", "torso", "body")
    for _ in range(4):
        com.set_target(config.data.subtree_com[0] + rng.uniform(-0.02, 0.02, 3))
        pose = hand.relative_pose(config)
        pose[:3, 3] += rng.uniform(-0.05, 0.05, 3)
        hand.set_target(pose)
        result = assert_same_step(config, [com, hand], [qpik.JointPositionLimit(model)])
        config.integrate(result.dq)
    hand.root = "pelvis"  # a public setting: the plan is rebuilt
    assert_same_step(config, [com, hand], [])


def test_missing_com_and_relative_targets_raise_as_in_python() -> None:
    config = qpik.Configuration(qpik.load_robot("humanoid"))
    with pytest.raises(qpik.InvalidTarget, match="ComTask has no target"):
        qpik.step(config, [qpik.ComTask()], 0.01)
    hand = qpik.RelativePoseTask("right_hand", "site", "torso", "body")
    with pytest.raises(qpik.InvalidTarget, match="RelativePoseTask on site 'right_hand'"):
        qpik.step(config, [hand], 0.01)
    with pytest.raises(qpik.InvalidFrame, match="no body named 'nope'"):
        qpik.step(config, [qpik.RelativePoseTask("right_hand", "site", "nope", "body")], 0.01)


class PythonCom(qpik.ComTask):
    """A subclass: the compiled path leaves it to Python."""


def test_compiled_solve_with_com_and_relative_goals_equals_the_python_loop() -> None:
    model = qpik.load_robot("humanoid")
    start = qpik.Configuration(model)
    results = []
    for com in (qpik.ComTask(cost=[1.0, 1.0, 0.0]), PythonCom(cost=[1.0, 1.0, 0.0])):
        com.set_target(start.data.subtree_com[0] + [0.03, -0.02, 0.0])
        hand = qpik.RelativePoseTask("right_hand", "site", "torso", "body")
        pose = hand.relative_pose(start)
        pose[:3, 3] += [0.05, 0.0, 0.05]
        hand.set_target(pose)
        damping = qpik.DampingTask(model, cost=1e-3)  # a posture would pull against the goals
        config = qpik.Configuration(model)
        limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
        results.append(qpik.solve(config, [com, hand, damping], limits, tol=1e-6, max_iters=80))
    ours, theirs = results
    assert (ours.iterations, ours.converged) == (theirs.iterations, theirs.converged)
    assert ours.converged
    np.testing.assert_allclose(ours.trajectory, theirs.trajectory, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ours.error_history, theirs.error_history, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "names", [None, ["hands"], ["sites", "mimic", "fixed"], ["loose", "pin"], ["tips", "mimic"]]
)
def test_equality_constraints_equal_the_reference(names: list[str] | None) -> None:
    model = mujoco.MjModel.from_xml_string(FOUR_BAR if names is None else TWO_ARMS)
    rng = np.random.default_rng(41 + len(names or []))
    config = qpik.Configuration(model)
    for index in range(8):
        if names is not None:
            config.update(random_two_arms_q(model, rng))
        else:
            config.update(rng.uniform(-1.0, 1.0, model.nq))
        frame = "mid" if names is None else "s1"
        task = qpik.PoseTask(frame, orientation_cost=0.0 if names is None else 0.5)
        task.set_target(near_pose(config, frame, "site", rng, 0.1))
        posture = qpik.PostureTask(model, cost=0.05, free_joints=True)
        limit = qpik.EqualityConstraintLimit(model, gain=rng.uniform(0.3, 1.0), names=names)
        limits: list[qpik.Limit] = [limit]  # (a speed limit could not close a random chain)
        damping = "adaptive" if index % 4 == 3 else rng.uniform(1e-2, 0.1)
        result = assert_same_step(config, [task, posture], limits, damping=damping)
        assert result.problem.equality_sources == tuple(
            (limit.name, label) for label in limit.labels
        )


def test_tendon_equalities_equal_the_reference() -> None:
    model = mujoco.MjModel.from_xml_string(HAND)
    rng = np.random.default_rng(53)
    config = qpik.Configuration(model)
    limit = qpik.EqualityConstraintLimit(model, gain=0.7)
    for _ in range(6):
        config.update(model.qpos0 + rng.normal(size=model.nq))
        posture = qpik.PostureTask(model)
        posture.set_target(model.qpos0 + rng.normal(size=model.nq))
        assert_same_step(config, [posture], [limit])


@pytest.mark.parametrize("gain", [1.0, 0.4])
def test_limited_ball_joints_equal_the_reference(gain: float) -> None:
    model = mujoco.MjModel.from_xml_string(BALLS)
    shoulder = model.joint("shoulder")
    largest = float(shoulder.range[1])
    rng = np.random.default_rng(43 if gain == 1.0 else 47)
    config = qpik.Configuration(model)
    rows = 0
    for index in range(16):
        q = random_configuration(model, rng)
        axis = rng.normal(size=3)
        angle = largest * rng.uniform(0.8, 1.05)  # inside, at and past the limit
        q[shoulder.qposadr[0] : shoulder.qposadr[0] + 4] = [
            np.cos(angle / 2),
            *(np.sin(angle / 2) * axis / np.linalg.norm(axis)),
        ]
        config.update(q)
        tip = qpik.PoseTask("tip", orientation_cost=0.3)
        tip.set_target(near_pose(config, "tip", "site", rng, 0.4))
        limits: list[qpik.Limit] = [qpik.JointPositionLimit(model, gain=gain, margin=0.01)]
        if index % 2:
            limits.append(qpik.JointVelocityLimit(model, 3.0))
        result = assert_same_step(config, [tip], limits, damping=rng.uniform(1e-2, 0.1))
        rows += result.problem.inequality is not None
    assert rows >= 4, "the rows near the limit must show up"


@pytest.mark.parametrize("detection", [0.1, 2.0])
def test_collision_avoidance_equals_the_reference(detection: float) -> None:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    hand = qpik.RelativePoseTask("left_hand", "site", "head", "geom", 1.0, 0.0)
    hand.set_target(np.eye(4))  # the centre of the head: the margin must hold it off
    margin = qpik.CollisionAvoidanceLimit(
        model,
        [(["left_hand", "left_forearm"], ["head", "chest", "torso", "pelvis"])],
        minimum_distance=0.02,
        detection_distance=detection,
    )
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), margin]
    tasks = [hand, qpik.PostureTask(model, cost=1e-2)]
    near = binding = 0
    for _ in range(60):
        result = assert_same_step(config, tasks, limits, conditioned=True)
        near += result.problem.inequality is not None
        binding += any(a.limit == margin.name for a in result.active)
        config.integrate(result.dq)
    assert near >= 20 and binding >= 5, "pairs come near, and their rows bind"
    plan = compiled.plan_for(config, tasks, limits)
    assert plan is not None and plan.core.daqp_heap_allocations() == 0


def test_self_collision_avoidance_equals_the_reference() -> None:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    hand = qpik.RelativePoseTask("left_hand", "site", "chest", "geom", 1.0, 0.0)
    hand.set_target(np.eye(4))  # into the chest: the "self" pairs must hold it off
    margin = qpik.CollisionAvoidanceLimit(model, "self", 0.02, 0.1)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), margin]
    tasks = [hand, qpik.PostureTask(model, cost=1e-2)]
    binding = 0
    for _ in range(40):
        result = assert_same_step(config, tasks, limits, conditioned=True)
        binding += any(a.limit == margin.name for a in result.active)
        config.integrate(result.dq)
    assert binding >= 5, "the self pairs' rows bind"


def test_collision_avoidance_against_a_plane_equals_the_reference() -> None:
    model = qpik.load_robot("humanoid")
    rng = np.random.default_rng(41)
    config = qpik.Configuration(model)
    floor = qpik.CollisionAvoidanceLimit(  # a capsule, a sphere and a box
        model, [(["right_hand", "head", "left_foot"], ["floor"])], 0.02, detection_distance=2.0
    )
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), floor]
    points = {"right_hand–floor": 2, "head–floor": 1, "left_foot–floor": 8}
    binding = 0
    for index in range(10):
        feet, whole_body = standing_humanoid(config, rng)
        damping = "adaptive" if index % 4 == 3 else rng.uniform(1e-3, 0.1)
        result = assert_same_step(
            config, [*feet, *whole_body], limits, damping=damping, conditioned=True
        )
        assert result.problem.inequality is not None
        sources = [label for _, label in result.problem.inequality_sources]
        for pair, count in points.items():  # a row per point, every point within detection
            assert len([s for s in sources if s.startswith(pair) and "step" not in s]) == count
        binding += any(a.limit == floor.name for a in result.active)
    assert binding >= 3, "the floor's rows must bind"


@pytest.mark.parametrize("levels", [False, True])
def test_a_step_solved_by_the_retry_fills_its_record_as_the_core_does(levels: bool) -> None:
    """What the compiled solve does with a step its DAQP did not solve: Python's QP answers it
    (compiled._Retry) into the record, which then reads as the core's own answer."""
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    feet = [qpik.PoseTask(f, "site", 10.0, 10.0) for f in ("left_foot", "right_foot")]
    for foot in feet:
        foot.set_target_from_configuration(config)
    hand = qpik.RelativePoseTask(
        "left_hand", "site", "head", "geom", 1.0, 0.0, priority=int(levels)
    )
    hand.set_target(np.eye(4))
    margin = qpik.CollisionAvoidanceLimit(model, [(["left_hand"], ["head", "chest"])], 0.02, 0.1)
    tasks = [*feet, hand, qpik.PostureTask(model, cost=1e-2, priority=int(levels))]
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), margin]
    checked = 0
    for _ in range(60):
        plan = compiled.plan_for(config, tasks, limits)
        assert plan is not None
        record = plan.core.step(0.01, 1e-2, None)
        core = compiled.CompiledStep(plan, record, 0.01)
        retried = record.copy()
        retried[: plan.nv] = np.nan
        start = plan.layout.multipliers
        retried[start : start + len(core.multipliers)] = np.nan
        retried[plan.exitflag] = -1.0
        assert compiled._Retry(plan, 0.01)(retried)
        python = compiled.CompiledStep(plan, retried, 0.01)
        assert python.exitflag == 1
        np.testing.assert_allclose(python.dq, core.dq, rtol=0, atol=1e-9)
        np.testing.assert_allclose(python.multipliers, core.multipliers, rtol=0, atol=1e-6)
        ours = binding(model, core.problem, core.solution)
        theirs = binding(model, python.problem, python.solution)
        assert sorted(map(str, ours)) == sorted(map(str, theirs))
        checked += any(a.limit == margin.name for a in ours)
        config.integrate(core.dq)
    assert checked >= 5, "the collision rows must bind"


def test_the_core_reads_a_target_of_any_layout_and_writes_no_copy(panda: mujoco.MjModel) -> None:
    """A float64 target in C order is read in place, any other array converted; a record is
    written in place, so one that would need converting is refused."""
    config = qpik.Configuration(panda)
    task = qpik.PoseTask("ee")
    task.set_target_from_configuration(config)
    plan = compiled.plan_for(config, [task], [])
    assert plan is not None
    pose = near_pose(config, "ee", "site", np.random.default_rng(3), 0.1)
    steps = []
    strided = np.repeat(pose, 2, axis=1)[:, ::2]
    misaligned = np.frombuffer(b"\0" + pose.tobytes(), np.uint8)[1:].view(float).reshape(4, 4)
    assert not misaligned.flags.aligned
    for layout in (pose, np.asfortranarray(pose), strided, misaligned, pose.tolist()):
        plan.core.set_target(0, layout)
        steps.append(plan.core.step(0.01, 1e-2, None))
    for step in steps[1:]:
        np.testing.assert_array_equal(step, steps[0])
    task.set_target(pose)
    np.testing.assert_array_equal(qpik.step(config, [task], 0.01).dq, steps[0][: panda.nv])
    size = plan.layout.size  # a record is written in place: never a converted copy of one
    for record in (np.empty(size, np.float32), np.empty(2 * size)[::2], np.zeros(size)[::-1]):
        with pytest.raises(TypeError, match="writeable float64 array in C order"):
            plan.core.step_integrate(0.01, 1e-2, None, record, False)


def test_a_changed_collision_setting_rebuilds_the_plan() -> None:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    hand = qpik.RelativePoseTask("left_hand", "site", "head", "geom", 1.0, 0.0)
    hand.set_target(np.eye(4))
    margin = qpik.CollisionAvoidanceLimit(model, [(["left_hand"], ["head"])], 0.02, 2.0)
    first = assert_same_step(config, [hand], [margin])
    margin.minimum_distance = 0.5  # far beyond the hand: its distance row now pushes it away
    second = assert_same_step(config, [hand], [margin])
    assert second.problem.inequality is not None and first.problem.inequality is not None
    assert second.problem.inequality.vector[0] != first.problem.inequality.vector[0]


def humanoid_scene() -> tuple[qpik.Configuration, list[qpik.Task], list[qpik.Limit]]:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    rng = np.random.default_rng(43)
    hand = qpik.PoseTask("right_hand", "site", orientation_cost=[1.0, 0.5, 0.0])
    hand.set_target(near_pose(config, "right_hand", "site", rng, 0.1))
    other = qpik.RelativePoseTask("left_hand", "site", "torso", "body", gain=0.5)
    pose = other.relative_pose(config)
    pose[:3, 3] += [0.03, 0.0, -0.02]
    other.set_target(pose)
    com = qpik.ComTask(cost=[1.0, 1.0, 0.0])
    com.set_target(config.data.subtree_com[0] + [0.02, -0.01, 0.0])
    tasks = [hand, other, com, qpik.PostureTask(model), qpik.DampingTask(model, cost=1e-3)]
    margin = qpik.CollisionAvoidanceLimit(model, [(["left_hand"], ["head"])], 0.02, 2.0)
    limits = [qpik.JointPositionLimit(model, margin=0.01), slow_humanoid(model), margin]
    return config, tasks, limits


def base_scene() -> tuple[qpik.Configuration, list[qpik.Task], list[qpik.Limit]]:
    model = qpik.load_robot("diffdrive_arm")
    config = qpik.Configuration(model)
    heading = qpik.BaseHeadingTask(model)
    heading.set_goal(1.0, 0.5, 0.2)
    base = qpik.PoseTask("base", "body", orientation_cost=0.0, gain=0.01)
    base.set_target(qpik.pose([1.0, 0.5, 0.0]))
    limits = [qpik.DiffDriveBase(model, max_wheel_speed=3.0), qpik.JointVelocityLimit(model)]
    return config, [heading, base], limits


def chain_scene() -> tuple[qpik.Configuration, list[qpik.Task], list[qpik.Limit]]:
    model = mujoco.MjModel.from_xml_string(FOUR_BAR)
    config = qpik.Configuration(model, [0.3, -0.2, 0.1])
    middle = qpik.PoseTask("mid", orientation_cost=0.0)
    middle.set_target(near_pose(config, "mid", "site", np.random.default_rng(47), 0.1))
    return config, [middle], [qpik.EqualityConstraintLimit(model, gain=0.5)]


SETTINGS: dict[str, object] = {
    "frame": "head",  # a site of the humanoid; the others have none: both paths raise alike
    "kind": "body",
    "root": "pelvis",
    "root_kind": "geom",
    "wheel_radius": 0.2,
    "track_width": 0.6,
    "max_wheel_speed": 1.0,
    "minimum_distance": 0.5,
    "detection_distance": 0.6,
    "max_step": 0.01,
}
"""The public settings of the built-in tasks and limits that may be replaced, with a new value
each: a plan is rebuilt when one changes. Everything else they expose is read-only."""

TUNING: dict[str, object] = {
    "cost": 0.5,
    "position_cost": [1.0, 0.0, 1.0],
    "orientation_cost": 0.0,
    "gain": 0.5,
    "priority": 1,
    "lm_damping": 0.2,
}
"""The tasks' settings beside :data:`SETTINGS`: weights, gain, level (tests/test_tuning.py)."""


def public_state(item: object) -> list[str]:
    """The public attributes of an object's own state: its properties and instance attributes
    (not methods, nor class-level settings such as ``scenario_keys``)."""
    return [
        name
        for name in dir(item)
        if not name.startswith("_")
        and (isinstance(inspect.getattr_static(item, name), property) or name in vars(item))
    ]


def assert_seen_alike(
    config: qpik.Configuration, tasks: list[qpik.Task], limits: list[qpik.Limit]
) -> None:
    """The compiled step equals the reference (its levels' where a priority makes several), or
    both raise the same error."""
    try:
        python = step_with(config, tasks, limits, step_options(0.01, 1e-2, "qp", "daqp", None))
    except qpik.QpikError as error:
        with pytest.raises(type(error), match=re.escape(str(error))):
            qpik.step(config, tasks, 0.01, limits)
        return
    if python.problem.levels:
        assert_same_strict_step(config, tasks, limits)
    else:
        assert_same_step(config, tasks, limits, conditioned=True)


def assert_read_only(owner: str, value: Any) -> None:
    """An array an object holds cannot be written or made writeable; other values are
    immutable (MuJoCo's own data excepted)."""
    if isinstance(value, np.ndarray):
        with pytest.raises(ValueError, match="read-only"):
            value[...] = 0.0
        with pytest.raises(ValueError, match="WRITEABLE"):
            value.flags.writeable = True
        return
    immutable = (tuple, str, int, float, type(None), mujoco.MjModel, mujoco.MjData)
    assert isinstance(value, immutable), f"{owner} is a mutable {type(value).__name__}"


@pytest.mark.parametrize("scene", [humanoid_scene, base_scene, chain_scene])
def test_no_write_to_a_task_or_limit_makes_the_paths_differ(
    scene: Callable[[], tuple[qpik.Configuration, list[qpik.Task], list[qpik.Limit]]],
) -> None:
    """Before: targets could be made writeable and edited, and cost arrays too; has_orientation,
    JointVelocityLimit.dofs, a configuration's data and others could be replaced; the compiled
    plan kept what it had copied (7.8e-6 to 2.4 apart). Every public attribute of every built-in
    now either refuses the write or is a setting both paths see; copies keep arrays read-only."""
    config, tasks, limits = scene()
    assert_seen_alike(config, tasks, limits)  # a plan is built: it must not go stale
    other_model = mujoco.MjModel.from_xml_string("<mujoco/>")
    for item in [config, *tasks, *limits]:
        owner = type(item).__name__
        settings = SETTINGS | TUNING if isinstance(item, qpik.Task) else SETTINGS
        for name in public_state(item):
            value = getattr(item, name)
            if value is not getattr(item, name):  # a fresh copy on each access: nothing shared
                continue
            assert_read_only(f"{owner}.{name}", value)
            for copied in (copy.copy(item), copy.deepcopy(item), pickle.loads(pickle.dumps(item))):
                if name != "data":
                    assert_read_only(f"a copy's {owner}.{name}", getattr(copied, name))
            if name == "model" and value is None:  # one that serves any model may be given one
                continue
            replaced = other_model if name == "model" else value
            try:
                setattr(item, name, replaced)
            except AttributeError:
                assert name not in settings, f"{owner}.{name} is a setting"
                continue
            assert name in settings, f"{owner}.{name} can be replaced behind the compiled plan"
            setattr(item, name, settings[name])
            assert_seen_alike(config, tasks, limits)
            setattr(item, name, value)
            assert_seen_alike(config, tasks, limits)
