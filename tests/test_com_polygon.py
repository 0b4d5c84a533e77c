"""ComPolygonLimit: the CoM's ground projection held inside the feet's polygon."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import qpik


def pull_hand_ahead(with_limit: bool, steps: int = 300) -> tuple[float, qpik.ComPolygonLimit]:
    """Feet held by their tasks, the right hand pulled 1.2 m ahead: the worst ``outside`` of the
    polygon over the steps, with or without the limit in the step."""
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    feet = [qpik.PoseTask(f, "site", position_cost=10.0, orientation_cost=10.0)
            for f in ("left_foot", "right_foot")]  # fmt: skip
    for foot in feet:
        foot.set_target(config.frame_pose(foot.frame, "site"))
    hand = qpik.PoseTask("right_hand", "site", orientation_cost=0.0, gain=0.05)
    target = config.frame_pose("right_hand", "site")
    target[:3, 3] += [1.2, 0.0, 0.0]
    hand.set_target(target)
    balance = qpik.ComPolygonLimit(model, feet=["left_foot", "right_foot"], margin=0.02)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    if with_limit:
        limits.append(balance)
    tasks = [*feet, hand, qpik.PostureTask(model, cost=1e-2)]
    worst = -np.inf
    for _ in range(steps):
        config.integrate(qpik.step(config, tasks, 0.01, limits).dq)
        worst = max(worst, balance.outside(config))
    return worst, balance


def test_the_com_stays_inside_the_feet_polygon_when_a_hand_is_pulled_ahead() -> None:
    held, balance = pull_hand_ahead(True)
    free, _ = pull_hand_ahead(False)
    assert held <= 1e-3
    assert free > 0.1  # without the limit the CoM leaves the feet's polygon
    # the feet's boxes: 4 corners of each sole's outline
    assert balance.polygon.shape == (4, 2)


def test_a_com_outside_is_brought_back() -> None:
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    com = config.data.subtree_com[0, :2]
    square = np.array([[0.05, -0.05], [0.15, -0.05], [0.15, 0.05], [0.05, 0.05]]) + com
    balance = qpik.ComPolygonLimit(model, polygon=square, max_step=0.005)
    assert balance.outside(config) == pytest.approx(0.05)
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model), balance]
    posture = qpik.PostureTask(model, cost=1e-2)
    before = balance.outside(config)
    for _ in range(40):
        config.integrate(qpik.step(config, [posture], 0.01, limits).dq)
        after = balance.outside(config)
        assert after <= max(before - 0.004, 1e-3)  # back by about max_step a step, then held
        before = after
    assert balance.outside(config) <= 1e-3


def test_the_rows_are_the_edges_first_order_change() -> None:
    """n_iᵀ J_c is the derivative of n_iᵀ c, and the vector the docstring's max(g gap, -s)."""
    model = qpik.load_robot("humanoid")
    config = qpik.Configuration(model)
    com = config.data.subtree_com[0, :2]
    square = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [0.0, 0.0]]) + com
    balance = qpik.ComPolygonLimit(model, polygon=square, margin=0.03, gain=0.5, max_step=0.01)
    rows = balance.inequality(config, 0.01)
    assert rows.matrix.shape == (4, model.nv) and len(rows.labels) == 4
    np.testing.assert_allclose(rows.vector, 0.5 * 0.07)
    dq = np.random.default_rng(0).normal(size=model.nv) * 1e-6
    q = config.q.copy()
    mujoco.mj_integratePos(model, q, dq, 1.0)
    change = balance.inequality(qpik.Configuration(model, q), 0.01).vector - rows.vector
    np.testing.assert_allclose(change, -0.5 * rows.matrix @ dq, rtol=1e-4, atol=1e-14)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({}, "give polygon"),
        ({"polygon": [[0, 0], [1, 0], [0, 1]], "feet": ["left_foot"]}, "not both"),
        ({"polygon": [[0, 0], [1, 0], [2, 0]]}, "not on one line"),
        ({"polygon": [[0, 0], [1, 0], [0, 1]], "margin": 0.5}, "margin must be less"),
        ({"polygon": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}, "polygon must have shape"),
    ],
)
def test_bad_polygons_are_refused(arguments: dict[str, object], message: str) -> None:
    with pytest.raises(qpik.QpikError, match=message):
        qpik.ComPolygonLimit(qpik.load_robot("humanoid"), **arguments)  # type: ignore[arg-type]
