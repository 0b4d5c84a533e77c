"""Every public call returns finite values that respect its limits, or raises a QpikError."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import qpsolvers
from helpers import solver_params
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import qpik

MODELS = {name: qpik.load_robot(name) for name in ("planar_2link", "panda", "ur5e")}

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
anything = st.one_of(
    st.none(),
    st.text(max_size=3),
    floats,
    st.integers(-3, 3),
    st.lists(floats, max_size=8),
    arrays(float, st.tuples(st.integers(0, 5), st.integers(0, 5)), elements=floats),
)


def _pose(quat: np.ndarray, position: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    if np.linalg.norm(quat) > 1e-3:
        matrix = np.empty(9)
        mujoco.mju_quat2Mat(matrix, quat / np.linalg.norm(quat))
        pose[:3, :3] = matrix.reshape(3, 3)
    pose[:3, 3] = position
    return pose


def checked(call: object, *args: object, **kwargs: object) -> object | None:
    """Run a call; a QpikError is a fine answer, any other exception fails the test."""
    try:
        return call(*args, **kwargs)  # type: ignore[operator]
    except qpik.QpikError as error:
        assert str(error), "a QpikError must say what went wrong"
        return None


VALID = {
    "target": st.one_of(
        st.builds(
            lambda quat, position: _pose(quat, position),
            arrays(float, 4, elements=st.floats(-1, 1)),
            arrays(float, 3, elements=st.floats(-5, 5)),
        ),
    ),
    "position_cost": st.one_of(st.floats(0.0, 10.0), arrays(float, 3, elements=st.floats(0, 5))),
    "orientation_cost": st.one_of(st.floats(0.0, 10.0), st.just(0.0)),
    "gain": st.floats(0.01, 1.0),
    "posture_cost": st.floats(0.0, 1.0),
    "damping": st.one_of(st.floats(0.0, 1.0), st.just("adaptive")),
    "dt": st.floats(1e-4, 1.0),
    "max_velocity": st.one_of(st.none(), st.floats(0.0, 5.0)),
    "position_gain": st.floats(0.01, 1.0),
}
INVALID = {
    "target": st.one_of(arrays(float, (4, 4), elements=floats), anything),
    "position_cost": st.one_of(st.floats(-5.0, -1e-9), anything),
    "orientation_cost": st.one_of(st.floats(-5.0, -1e-9), anything),
    "gain": st.one_of(st.floats(-1.0, 0.0), st.floats(1.0001, 5.0), anything),
    "posture_cost": st.one_of(st.floats(-1.0, -1e-9), anything),
    "damping": st.one_of(st.floats(-1.0, -1e-9), anything),
    "dt": st.one_of(st.floats(-1.0, 0.0), anything),
    "max_velocity": st.one_of(st.floats(-5.0, -1e-9), anything),
    "position_gain": st.one_of(st.floats(-1.0, 0.0), anything),
}


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    data=st.data(),
    name=st.sampled_from(sorted(MODELS)),
    q_scale=st.floats(0.0, 2.0),
    q_noise=st.integers(0, 2**32 - 1),
    broken=st.sampled_from([None, None, None, *sorted(VALID)]),
    method=st.sampled_from(["qp", "dls", "pinv", "transpose"]),
    solver=st.sampled_from(sorted(qpik.qp.backends.TUNED)),
)
@pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # starts outside on purpose
def test_step_answers_finite_and_within_limits_or_raises_qpik_errors(
    data: st.DataObject,
    name: str,
    q_scale: float,
    q_noise: int,
    broken: str | None,
    method: str,
    solver: str,
) -> None:
    """Valid inputs everywhere, or all valid but one (``broken``) drawn from junk."""
    value = {key: data.draw(INVALID[key] if key == broken else VALID[key]) for key in VALID}
    model = MODELS[name]
    rng = np.random.default_rng(q_noise)
    q = model.qpos0 + q_scale * rng.uniform(-4.0, 4.0, size=model.nq)  # inside and outside ranges
    config = qpik.Configuration(model, q)
    try:
        task = qpik.PoseTask(
            "ee", "site", value["position_cost"], value["orientation_cost"], value["gain"]
        )
        task.set_target(value["target"])
        posture = qpik.PostureTask(model, value["posture_cost"])
        limits = [
            qpik.JointPositionLimit(model, value["position_gain"]),
            qpik.JointVelocityLimit(model, value["max_velocity"]),
        ]
        result = qpik.step(
            config,
            [task, posture],
            value["dt"],
            limits=limits,
            damping=value["damping"],
            method=method,  # type: ignore[arg-type]
            solver=solver if solver in qpsolvers.available_solvers else "daqp",
        )
    except qpik.QpikError as error:
        if broken is None:  # only a (numerically) undamped, singular system may fail, and say so
            assert isinstance(error, qpik.NoSolutionFound), f"valid input was refused: {error}"
            assert value["damping"] < 1e-6 and error.problem is not None
        return
    assert np.all(np.isfinite(result.dq)) and np.all(np.isfinite(result.velocity))
    if method == "qp":
        problem = result.problem
        assert np.all(result.dq >= problem.lower) and np.all(result.dq <= problem.upper)
        assert limits[1].speed_violation(result.dq, result.dt) <= 1e-12
        before = limits[0].range_violation(config.q)
        config.integrate(result.dq)
        assert limits[0].range_violation(config.q) <= before + 1e-12


@pytest.mark.parametrize("solver", solver_params())
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), zero_speed=st.booleans())
@pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange")  # starts outside on purpose
def test_every_backend_keeps_limits_from_outside_the_range(
    solver: str, seed: int, zero_speed: bool
) -> None:
    model = MODELS["panda"]
    rng = np.random.default_rng(seed)
    q = rng.uniform(model.jnt_range[:, 0] - 0.5, model.jnt_range[:, 1] + 0.5)
    config = qpik.Configuration(model, q)
    task = qpik.PoseTask("ee")
    task.set_target(_pose(rng.uniform(-1, 1, 4), rng.uniform(-1.5, 1.5, 3)))
    position = qpik.JointPositionLimit(model)
    velocity = qpik.JointVelocityLimit(model, 0.0 if zero_speed else 0.1)
    result = qpik.step(config, [task], 0.01, limits=[position, velocity], solver=solver)
    assert np.all(np.isfinite(result.dq))
    assert velocity.speed_violation(result.dq, 0.01) <= 1e-9
    before = position.range_violation(config.q)
    config.integrate(result.dq)
    assert position.range_violation(config.q) <= before + 1e-9


@settings(max_examples=60, deadline=None)
@given(value=anything)
def test_public_constructors_and_setters_reject_junk_with_qpik_errors(value: object) -> None:
    model = MODELS["panda"]
    config = qpik.Configuration(model)
    for call in (
        lambda: qpik.Configuration(model, value),  # type: ignore[arg-type]
        lambda: config.update(value),  # type: ignore[arg-type]
        lambda: config.integrate(value),  # type: ignore[arg-type]
        lambda: config.frame_pose(value, "site"),  # type: ignore[arg-type]
        lambda: qpik.PoseTask("ee").set_target(value),  # type: ignore[arg-type]
        lambda: qpik.PostureTask(model).set_target(value),  # type: ignore[arg-type]
        lambda: qpik.PostureTask(model, cost=value),  # type: ignore[arg-type]
        lambda: qpik.JointVelocityLimit(model, value),  # type: ignore[arg-type]
        lambda: qpik.load_robot(value),  # type: ignore[arg-type]
    ):
        checked(call)
