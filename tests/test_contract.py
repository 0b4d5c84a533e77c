"""The contract of every task and limit with a compiled kernel: a class joins by registering.

Each test runs over :data:`qpik.kernels.KERNELS`, building the class from its registry entry's
example (a robot and a scenario table): its Jacobian is the derivative of its error, its
compiled step is the Python reference's to 1e-12, its copies step as it does, its scenario
table builds what its constructor builds, bad arguments raise errors that name them, and its
rows' labels are those of the binding report.
"""

from __future__ import annotations

import copy
import inspect
import json
import pickle
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
from helpers import finite_difference
from test_compiled import assert_same_step

import qpik
from qpik import compiled, kernels
from qpik._util.schema import construct
from qpik.experiments.scenario import load_scenario
from qpik.kernels import KERNELS, Setting
from qpik.solve import random_configuration

pytestmark = pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # random steps

Item = qpik.Task | qpik.Limit
CLASSES = sorted(KERNELS, key=lambda cls: KERNELS[cls].name)
TASKS = [cls for cls in CLASSES if issubclass(cls, qpik.Task)]
LIMITS = [cls for cls in CLASSES if issubclass(cls, qpik.Limit)]


def ids(cls: type) -> str:
    return KERNELS[cls].name


def example_model(cls: type) -> mujoco.MjModel:
    robot = KERNELS[cls].example.robot
    if robot.lstrip().startswith("<"):
        return mujoco.MjModel.from_xml_string(robot)
    return qpik.load_robot(robot)


def example(cls: type, model: mujoco.MjModel, config: qpik.Configuration) -> Any:
    """The registry's example of ``cls``, built from its scenario table."""
    table = dict(KERNELS[cls].example.scenario)
    if issubclass(cls, qpik.Task):
        return cls.from_scenario(table, model, config)
    return cls.from_scenario(table, model)


def random_start(model: mujoco.MjModel, rng: np.random.Generator) -> qpik.Configuration:
    """A random configuration inside the ranges, moved by up to 0.3 in every DOF (the free
    joints' and unlimited ones' too)."""
    config = qpik.Configuration(model, random_configuration(model, rng))
    config.integrate(rng.uniform(-0.3, 0.3, model.nv))
    return config


def driver(model: mujoco.MjModel, rng: np.random.Generator) -> qpik.PostureTask:
    """A task that moves every DOF, for a limit to hold back."""
    posture = qpik.PostureTask(model, cost=1.0, free_joints=True)
    posture.set_target(random_start(model, rng).q)
    return posture


def problem_of(cls: type, item: Any, model: mujoco.MjModel, rng: np.random.Generator) -> Any:
    """The tasks and limits of a step that exercises ``item``."""
    if issubclass(cls, qpik.Task):
        return [item], []
    return [driver(model, rng)], [item]


def test_the_registry_and_the_core_have_the_same_kernels() -> None:
    assert {KERNELS[cls].name for cls in TASKS} == set(compiled._core.TASK_KERNELS)
    assert {KERNELS[cls].name for cls in LIMITS} == set(compiled._core.LIMIT_KERNELS)
    assert len(TASKS) + len(LIMITS) == len(KERNELS)
    for cls in CLASSES:
        assert cls.scenario_type is not None, f"{cls.__name__} has no scenario type"


@pytest.mark.parametrize("cls", CLASSES, ids=ids)
def test_alone_it_takes_the_compiled_path(cls: type) -> None:
    model = example_model(cls)
    config = qpik.Configuration(model)
    tasks, limits = problem_of(cls, example(cls, model, config), model, np.random.default_rng(1))
    assert compiled.plan_for(config, tasks, limits) is not None
    result = qpik.step(config, tasks, 0.01, limits)
    assert isinstance(result.computed, compiled.CompiledStep)


@pytest.mark.parametrize("cls", CLASSES, ids=ids)
def test_the_compiled_step_is_the_reference(cls: type) -> None:
    """At random configurations, with a fixed and an adaptive damping: the problem to 1e-12,
    the step to 1e-12 or, where H is ill-conditioned (a lone pose task that frees an axis, at
    a small damping), to the rounding of a backward-stable solve, κ(H) ε of it
    (:func:`test_compiled.assert_same_step`)."""
    model = example_model(cls)
    rng = np.random.default_rng(2)
    for index in range(6):
        config = random_start(model, rng)
        tasks, limits = problem_of(cls, example(cls, model, config), model, rng)
        damping = "adaptive" if index % 3 == 2 else rng.uniform(1e-3, 0.1)
        assert_same_step(config, tasks, limits, damping=damping, conditioned=True)


@pytest.mark.parametrize("cls", TASKS, ids=ids)
def test_the_jacobian_is_the_derivative_of_the_error(cls: type) -> None:
    """:math:`J v = -\\partial e / \\partial q \\cdot v` by central differences on the manifold;
    along its own DOFs for a "partial" Jacobian; a "metric" task's error is 0 at a fresh
    configuration (its Jacobian weighs the step; its error is 0, or the previous step)."""
    model = example_model(cls)
    rng = np.random.default_rng(3)
    for _ in range(5):
        config = random_start(model, rng)
        task = example(cls, model, config)
        config = random_start(model, rng)
        jacobian = task.jacobian(config)
        assert jacobian.shape == (len(task.cost), model.nv)
        kind = KERNELS[cls].jacobian
        if kind == "metric":  # e does not depend on q: 0, but for the step it was given last
            fresh = qpik.Configuration(model, config.q)
            np.testing.assert_array_equal(task.error(fresh), 0.0)
            continue
        directions = [rng.normal(size=model.nv) for _ in range(3)]
        if kind == "partial":
            directions = [np.eye(model.nv)[j] for j in np.flatnonzero(np.any(jacobian, axis=0))]
        for v in directions:
            fd = finite_difference(task, config, v)
            np.testing.assert_allclose(jacobian @ v, fd, rtol=1e-5, atol=2e-6)


def toml(value: Any) -> str:
    """``value`` as a TOML value (strings, numbers, booleans, arrays and inline tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml(v)}" for k, v in value.items()) + "}"
    return "[" + ", ".join(toml(item) for item in value) + "]"


def same_kernel(ours: Any, theirs: Any, model: mujoco.MjModel, target: bool = True) -> None:
    """Two instances make the same kernel: parameters, settings and (``target``) target."""
    mine, other = ours.kernel_parameters(model), theirs.kernel_parameters(model)
    assert mine.keys() == other.keys()
    for name, value in mine.items():
        np.testing.assert_array_equal(value, other[name], err_msg=name)
    assert ours.kernel_settings() == theirs.kernel_settings()
    if target and isinstance(ours, qpik.Task):
        np.testing.assert_array_equal(ours.kernel_target(), theirs.kernel_target())


COPIES: dict[str, Callable[[Any], Any]] = {
    "copy": copy.copy,
    "deepcopy": copy.deepcopy,
    "pickle": lambda item: pickle.loads(pickle.dumps(item)),
}


@pytest.mark.parametrize("cls", CLASSES, ids=ids)
def test_a_changed_setting_is_seen(cls: type) -> None:
    """Each kernel setting is a Setting (assigning it moves qpik.kernels.changes) or a read-only
    property (what changes it calls changed()): a plan compares settings only after a change."""
    model = example_model(cls)
    item = example(cls, model, qpik.Configuration(model))
    watched = []
    for klass in cls.__mro__:
        for name, attribute in vars(klass).items():
            if isinstance(attribute, Setting):
                before = kernels.changes
                setattr(item, name, getattr(item, name))
                assert kernels.changes != before, name
                watched.append(getattr(item, name))
            elif isinstance(attribute, property) and attribute.fset is None:
                watched.append(getattr(item, name))
    for value in item.kernel_settings():
        assert any(value is other for other in watched), value


@pytest.mark.parametrize("how", list(COPIES))
@pytest.mark.parametrize("cls", CLASSES, ids=ids)
def test_a_copy_steps_as_the_original(cls: type, how: str) -> None:
    model = example_model(cls)
    rng = np.random.default_rng(4)
    start = random_start(model, rng)
    item = example(cls, model, start)
    tasks, limits = problem_of(cls, item, model, rng)
    copied = COPIES[how](item)
    assert type(copied) is cls
    same_kernel(copied, item, model)
    copied_tasks, copied_limits = problem_of(cls, copied, model, np.random.default_rng(4))
    if limits:
        copied_tasks = tasks  # the same driver
    ours = qpik.step(qpik.Configuration(model, start.q), tasks, 0.01, limits)
    theirs = qpik.step(qpik.Configuration(model, start.q), copied_tasks, 0.01, copied_limits)
    assert isinstance(theirs.computed, compiled.CompiledStep)
    np.testing.assert_array_equal(ours.dq, theirs.dq)
    np.testing.assert_array_equal(ours.problem.jacobian, theirs.problem.jacobian)


@pytest.mark.parametrize("cls", CLASSES, ids=ids)
def test_a_scenario_file_builds_what_the_constructor_builds(cls: type, tmp_path: Path) -> None:
    """The example's table, written into a scenario file of its robot and read back, builds the
    instance its ``from_scenario`` builds, and the same constructor arguments do too."""
    entry = KERNELS[cls].example
    robot = entry.robot
    if robot.lstrip().startswith("<"):
        (tmp_path / "robot.xml").write_text(robot)
        robot = "robot.xml"
    table = "".join(f"{key} = {toml(value)}\n" for key, value in entry.scenario.items())
    kind = "tasks" if issubclass(cls, qpik.Task) else "limits"
    path = tmp_path / "example.toml"
    path.write_text(
        f'robot = "{robot}"\n[[tasks]]\ntype = "com"\n'  # a goal: any model has a centre of mass
        f'[[{kind}]]\ntype = "{cls.scenario_type}"\n{table}'
    )
    scenario = load_scenario(path)
    read = scenario.tasks[1] if kind == "tasks" else scenario.limits[0]
    assert type(read) is cls
    model = scenario.model
    same_kernel(read, example(cls, model, scenario.configuration()), model)
    parameters = inspect.signature(cls).parameters
    arguments = {k: v for k, v in entry.scenario.items() if k in parameters}
    same_kernel(read, construct(cls, arguments, model), model, target=False)


def numeric_parameters(cls: type) -> list[str]:
    """The constructor's parameters that take numbers (as their annotations say)."""
    return [
        name
        for name, parameter in inspect.signature(cls).parameters.items()
        if name != "model"
        and any(word in str(parameter.annotation) for word in ("float", "int", "ArrayLike"))
    ]


@pytest.mark.parametrize("bad", [float("nan"), "x"])
@pytest.mark.parametrize("cls", CLASSES, ids=ids)
def test_a_bad_argument_raises_an_error_that_names_it(cls: type, bad: object) -> None:
    model = example_model(cls)
    parameters = inspect.signature(cls).parameters
    arguments = {k: v for k, v in KERNELS[cls].example.scenario.items() if k in parameters}
    names = numeric_parameters(cls)
    assert names, f"{cls.__name__} takes no number to check"
    for name in names:
        with pytest.raises(qpik.QpikError, match=name):
            construct(cls, arguments | {name: bad}, model)


@pytest.mark.parametrize("cls", LIMITS, ids=ids)
def test_the_rows_labels_are_the_binding_reports(cls: type) -> None:
    """Its kernel's labels are non-empty and unique, and its own rows carry them."""
    model = example_model(cls)
    rng = np.random.default_rng(5)
    config = random_start(model, rng)
    limit = example(cls, model, config)
    labels = limit.kernel_labels()
    for kind in (labels.equalities, labels.inequalities):
        assert all(isinstance(label, str) and label for label in kind)
    assert len(set(labels.equalities)) == len(labels.equalities)
    assert len(set(labels.inequalities)) == len(labels.inequalities)
    for _ in range(4):
        config = random_start(model, rng)
        equality, inequality = limit.equality(config, 0.01), limit.inequality(config, 0.01)
        if equality is not None:
            assert equality.labels == labels.equalities
        if inequality is not None:
            assert set(inequality.labels) <= set(labels.inequalities)
    start = qpik.Configuration(model)  # where the example's rows hold (random ones may clash)
    result = qpik.step(start, [driver(model, rng)], 0.01, [limit])
    for row in result.problem.equality_sources + result.problem.inequality_sources:
        assert row[0] == limit.name
        assert row[1] in labels.equalities + labels.inequalities
