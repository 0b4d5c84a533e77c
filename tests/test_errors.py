"""Bad input raises a QpikError subclass that says what would be valid; a step is never NaN."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import qpik

PANDA = qpik.load_robot("panda")


def reaching() -> tuple[qpik.Configuration, qpik.PoseTask]:
    config = qpik.Configuration(PANDA)
    task = qpik.PoseTask("ee")
    task.set_target_from_configuration(config)
    return config, task


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"dt": 0.0}, qpik.InvalidParameter, "dt must be > 0"),
        ({"dt": -0.01}, qpik.InvalidParameter, "dt must be > 0"),
        ({"dt": float("nan")}, qpik.NonFiniteValue, "dt must be finite"),
        ({"dt": "0.1"}, qpik.InvalidParameter, "dt must be a number"),
        ({"damping": -1e-3}, qpik.InvalidParameter, "damping must be >= 0"),
        ({"damping": float("inf")}, qpik.NonFiniteValue, "damping"),
        ({"method": "newton"}, qpik.InvalidParameter, "'qp', 'dls', 'pinv', 'transpose'"),
        (
            {"solver": "gurobi"},
            qpik.InvalidParameter,
            "gurobi. is not installed; installed: .*daqp",
        ),
        ({"solver": "dapq"}, qpik.InvalidParameter, "dapq. is not installed .did you mean .daqp."),
        ({"method": "transpose", "gamma": -1.0}, qpik.InvalidParameter, "gamma must be > 0"),
        ({"limits": "joint"}, qpik.InvalidParameter, "list of Limits"),
        ({"limits": [object()]}, qpik.InvalidParameter, "must hold Limits"),
    ],
)
def test_bad_step_arguments(kwargs: dict[str, object], error: type, message: str) -> None:
    config, task = reaching()
    arguments: dict[str, object] = {"dt": 0.01} | kwargs
    with pytest.raises(error, match=message):
        qpik.step(config, [task], **arguments)  # type: ignore[arg-type]


def test_bad_tasks() -> None:
    config, _ = reaching()
    with pytest.raises(qpik.InvalidParameter, match="at least one task"):
        qpik.step(config, [], dt=0.01)
    with pytest.raises(qpik.InvalidParameter, match="must hold Tasks"):
        qpik.step(config, ["ee"], dt=0.01)  # type: ignore[list-item]


@pytest.mark.parametrize(
    ("q", "error"),
    [
        (np.zeros(6), qpik.InvalidShape),
        (np.full(7, np.nan), qpik.NonFiniteValue),
        (np.full(7, np.inf), qpik.NonFiniteValue),
        ("home", qpik.InvalidShape),
    ],
)
def test_bad_configurations(q: object, error: type) -> None:
    config, _ = reaching()
    with pytest.raises(error, match=r"q must"):
        config.update(q)  # type: ignore[arg-type]
    with pytest.raises(error):
        qpik.Configuration(PANDA, q)  # type: ignore[arg-type]
    with pytest.raises(qpik.QpikError, match=r"dq must"):
        config.integrate(np.full(7, np.nan) if error is qpik.NonFiniteValue else np.zeros(3))


@pytest.mark.parametrize(
    "target",
    [np.full((4, 4), np.nan), np.eye(3), np.diag([2.0, 1.0, 1.0, 1.0]), [[1, 2], [3, 4]], None],
)
def test_bad_targets_raise_qpik_errors(target: object) -> None:
    with pytest.raises(qpik.QpikError, match="target"):
        qpik.PoseTask("ee").set_target(target)  # type: ignore[arg-type]


def test_singular_dls_without_damping_is_an_error_not_nan() -> None:
    model = qpik.load_robot("planar_2link")
    config = qpik.Configuration(model, [0.0, 0.0])
    task = qpik.PoseTask("ee", orientation_cost=0.0)
    target = np.eye(4)
    target[0, 3] = 5.0
    task.set_target(target)
    with pytest.raises(qpik.NoSolutionFound, match="use a larger damping"):
        qpik.step(config, [task], dt=0.01, damping=0.0, method="dls")


@settings(max_examples=60, deadline=None)
@given(
    q=arrays(float, 7, elements=st.floats(-4.0, 4.0)),
    position=arrays(float, 3, elements=st.floats(-3.0, 3.0)),
    damping=st.floats(1e-4, 1.0),
    dt=st.floats(1e-4, 0.5),
    method=st.sampled_from(["qp", "dls", "pinv", "transpose"]),
)
@pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # starts outside on purpose
def test_steps_are_finite_and_within_limits(
    q: np.ndarray, position: np.ndarray, damping: float, dt: float, method: str
) -> None:
    config = qpik.Configuration(PANDA, q)
    task = qpik.PoseTask("ee")
    target = np.eye(4)
    target[:3, 3] = position
    task.set_target(target)
    limits = [qpik.JointPositionLimit(PANDA), qpik.JointVelocityLimit(PANDA)]
    result = qpik.step(config, [task], dt, limits=limits, damping=damping, method=method)  # type: ignore[arg-type]
    assert np.all(np.isfinite(result.dq))
    if method == "qp":
        problem = result.problem
        assert np.all(result.dq >= problem.lower) and np.all(result.dq <= problem.upper)
        moved = config.q
        mujoco.mj_integratePos(PANDA, moved, result.dq, 1.0)
        assert limits[0].range_violation(moved) <= max(limits[0].range_violation(q), 1e-9)


def test_settings_that_caches_depend_on_are_read_only() -> None:
    config, task = reaching()
    posture = qpik.PostureTask(PANDA)
    speed = qpik.JointVelocityLimit(PANDA, 1.0)
    for owner, name in (
        (task, "transform_target_to_world"),
        (posture, "target"),
        (speed, "max_velocity"),
        (qpik.JointPositionLimit(PANDA), "gain"),
    ):
        with pytest.raises(AttributeError):
            setattr(owner, name, 0.5)
    for array in (task.cost, task.transform_target_to_world, posture.target, speed.max_velocity):
        assert array is not None and not array.flags.writeable
    problem = qpik.step(config, [task], 0.01).problem
    with pytest.raises(AttributeError):
        problem.damping = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("huge", [10**400, -(10**400)])
def test_integers_too_large_for_a_float_raise_qpik_errors(huge: int) -> None:
    config, task = reaching()
    for call in (
        lambda: qpik.step(config, [task], dt=huge),
        lambda: qpik.step(config, [task], 0.01, damping=huge),
        lambda: config.update([huge] * 7),
        lambda: qpik.PoseTask("ee", position_cost=huge),
        lambda: qpik.JointVelocityLimit(PANDA, huge),
    ):
        with pytest.raises(qpik.QpikError):
            call()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_iters": 2**31}, "max_iters must be an int from 0 to 2147483647"),
        ({"restarts": 2**63}, "restarts must be an int from 0 to 2147483647"),
        ({"seed": -1}, "seed must be an int >= 0 or None"),
    ],
)
@pytest.mark.parametrize("solver", ["daqp", "quadprog"])
def test_solve_checks_counts_and_seeds_before_it_moves(
    kwargs: dict[str, int], message: str, solver: str
) -> None:
    config, task = reaching()
    target = config.frame_pose("ee")
    target[:3, 3] = [2.0, 0.0, 0.5]  # out of reach: every attempt runs out, restarts are drawn
    task.set_target(target)
    start = config.q
    options = {"max_iters": 40, "restarts": 2, **kwargs}
    with pytest.raises(qpik.InvalidParameter, match=message):
        qpik.solve(config, [task], solver=solver, **options)  # type: ignore[arg-type]
    np.testing.assert_array_equal(config.q, start)


def test_adaptive_damping_takes_any_valid_threshold_and_checks_later_settings() -> None:
    config, task = reaching()
    tiny = qpik.AdaptiveDamping(threshold=1e-300)
    for solver in ("daqp", "quadprog"):  # compiled and Python paths
        result = qpik.step(config, [task], 0.01, damping=tiny, solver=solver)
        assert result.problem.damping == pytest.approx(tiny.min_damping, rel=1e-12)
    for name, value in (("threshold", 0.0), ("max_damping", -1.0), ("min_damping", np.nan)):
        with pytest.raises(qpik.QpikError, match=name):
            setattr(tiny, name, value)
    assert (tiny.threshold, tiny.max_damping) == (1e-300, 0.1)
    tiny.max_damping = 0.5
    assert repr(qpik.AdaptiveDamping(1e-300, 0.5)) == repr(tiny)
