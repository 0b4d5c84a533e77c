"""FloorLimit: every robot geom kept above a ground plane, compiled as the reference."""

from __future__ import annotations

import numpy as np
import pytest
from test_compiled import assert_same_step

import qpik


def _pitched(x: float, y: float, z: float, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return qpik.pose([x, y, z], rotation=np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))


def _stamp(speed: float, steps: int = 200, dt: float = 0.01, check: bool = False):
    """The humanoid's feet and pelvis pulled 0.1 m into the floor while they swing and pitch, at
    joint speed limits of ``speed`` [rad/s]: the lowest clearance after each step, and the
    steps; with ``check``, each step is held equal to the Python reference's."""
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    names = ("left_foot", "right_foot", "pelvis")
    tasks: list[qpik.Task] = [qpik.PoseTask(name, "body", position_cost=10.0) for name in names]
    posture = qpik.PostureTask(model, cost=1e-3)
    posture.set_target(config.q)
    hinges = {model.joint(j).name: speed for j in range(1, model.njnt)}
    floor = qpik.FloorLimit(model)
    limits = [
        qpik.JointPositionLimit(model),
        qpik.JointVelocityLimit(model, {**hinges, "root": (speed / 8, speed / 3)}),
        floor,
    ]
    lowest, dqs = [], []
    for k in range(steps):
        swing = np.sin(2 * np.pi * k / 100)
        swings = zip(tasks, (0.3, -0.3, 0.0), (0.1, -0.1, 0.0), (0.6, -0.6, 0.3), strict=True)
        for task, x, y, pitch in swings:
            task.set_target(_pitched(x * swing, y, -0.1, pitch * swing))
        if check:
            assert_same_step(config, [*tasks, posture], limits, dt, damping=1e-3)
        result = qpik.step(config, [*tasks, posture], dt=dt, limits=limits, damping=1e-3)
        config.integrate(result.dq)
        lowest.append(floor.clearances(config).min())
        dqs.append(result.dq)
    return np.array(lowest), np.array(dqs)


def test_feet_pulled_into_the_floor_stay_on_it() -> None:
    # At 0.01 rad a step the second-order loss of a first-order row is below 1e-6 m.
    lowest, _ = _stamp(speed=1.0)
    assert lowest.min() > -1e-6


@pytest.mark.parametrize(("speed", "bound"), [(4.0, 5e-4), (12.0, 6e-3)])
def test_what_the_floor_holds_at_speed_is_the_second_order_loss(speed: float, bound: float) -> None:
    # The loss grows as the square of the step: 0.04 rad a step loses < 0.5 mm, 0.12 rad < 6 mm,
    # and the next step takes it back (no drift: the last half is no deeper than the first).
    lowest, _ = _stamp(speed=speed)
    assert lowest.min() > -bound
    assert lowest[100:].min() > -bound


def test_without_the_floor_the_feet_go_through_it() -> None:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    feet = [
        qpik.PoseTask(name, "body", orientation_cost=0.0) for name in ("left_foot", "right_foot")
    ]
    for task in feet:
        task.set_target(config.frame_pose(task.frame, "body") @ qpik.pose([0.0, 0.0, -0.1]))
    floor = qpik.FloorLimit(model)
    for _ in range(20):
        config.integrate(qpik.step(config, feet, dt=0.01, damping=1e-3).dq)
    assert floor.clearances(config).min() < -0.05
    assert floor.violation(config.q, np.zeros(model.nv), 0.01)["floor [m]"] > 0.05


def test_the_compiled_floor_steps_as_the_reference_below_and_above_it() -> None:
    lowest, _ = _stamp(speed=12.0, steps=40, check=True)
    assert lowest.min() < 0.0  # some steps began below the floor: restoring rows were exercised


def test_the_floor_rows_and_labels() -> None:
    model = qpik.load_robot("humanoid")
    floor = qpik.FloorLimit(model, geoms=["left_foot"], height=0.5, margin=0.01)
    config = qpik.Configuration(model)
    assert floor.kernel_labels().inequalities == tuple(
        f"floor left_foot point {k}" for k in range(8)
    )
    rows = floor.inequality(config, 0.01)
    assert rows is not None and len(rows.vector) == 8
    np.testing.assert_allclose(rows.vector, -floor.max_step)  # far below: lifted at max_step
    high = qpik.FloorLimit(model, geoms=["left_foot"], height=-1.0)
    assert high.inequality(config, 0.01) is None  # farther than detection_distance: no row


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [
        ({"geoms": ["floor"]}, qpik.InvalidParameter),
        ({"geoms": ["nowhere"]}, qpik.InvalidFrame),
        ({"margin": 0.2, "detection_distance": 0.1}, qpik.InvalidParameter),
        ({"gain": 0.0}, qpik.InvalidParameter),
        ({"height": float("nan")}, qpik.QpikError),
    ],
)
def test_bad_floors_are_refused(kwargs: dict, error: type) -> None:
    with pytest.raises(error):
        qpik.FloorLimit(qpik.load_robot("humanoid"), **kwargs)
