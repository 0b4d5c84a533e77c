"""KineticEnergyTask: its term is ½ c² Δqᵀ M(q) Δq, and it makes the inertia-weighted step."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

import qpik
from qpik.solve import random_configuration


def inertia(model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    """M(q) ``(nv, nv)`` as mj_forward leaves it, column by column."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    full, column = np.empty((model.nv, model.nv)), np.empty(model.nv)
    for j, unit in enumerate(np.eye(model.nv)):
        mujoco.mj_mulM(model, data, column, unit)
        full[:, j] = column
    return full


def kinetic_energy(model: mujoco.MjModel, q: np.ndarray, velocity: np.ndarray) -> float:
    """MuJoCo's own kinetic energy [J] at ``q`` moving at ``velocity`` (``data.energy[1]``)."""
    model = copy.deepcopy(model)
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q, velocity
    mujoco.mj_forward(model, data)
    return float(data.energy[1])


@pytest.mark.parametrize("robot", ["humanoid", "panda", "diffdrive_arm"])
def test_its_term_is_c_squared_dt_squared_the_kinetic_energy_of_the_step(robot: str) -> None:
    """½‖c (J Δq − g e)‖² = ½ c² Δqᵀ M Δq = c² dt² E(q̇ = Δq / dt), E MuJoCo's own."""
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(1)
    cost, dt = 0.7, 0.01
    task = qpik.KineticEnergyTask(model, cost=cost)
    for _ in range(3):
        config = qpik.Configuration(model, random_configuration(model, rng))
        jacobian = task.jacobian(config)
        np.testing.assert_array_equal(jacobian, np.triu(jacobian))
        mass = inertia(model, config.q)
        np.testing.assert_allclose(jacobian.T @ jacobian, mass, rtol=0, atol=1e-12 * mass.max())
        residual = task.residual(config)
        np.testing.assert_array_equal(residual.target, 0.0)
        dq = rng.uniform(-0.05, 0.05, model.nv)
        term = 0.5 * np.sum((residual.jacobian @ dq - residual.target) ** 2)
        energy = kinetic_energy(model, config.q, dq / dt)
        assert term == pytest.approx(cost**2 * dt**2 * energy, rel=1e-10)


def test_a_small_cost_makes_the_inertia_weighted_least_squares_step(
    panda: mujoco.MjModel,
) -> None:
    r"""With the pose rows A, b of a redundant arm (3 position rows, 7 joints), no damping and a
    small c, the step tends to :math:`M^{-1} A^\top (A M^{-1} A^\top)^{-1} b`, the exact step
    of least kinetic energy; a DampingTask's tends to the least Euclidean one, :math:`A^+ b`,
    instead (their difference is O(c²) relative, the steps' own O(1))."""
    rng = np.random.default_rng(2)
    config = qpik.Configuration(panda, random_configuration(panda, rng))
    hand = qpik.PoseTask("ee", orientation_cost=0.0)
    target = config.frame_pose("ee")
    target[:3, 3] += [0.02, -0.01, 0.015]
    hand.set_target(target)
    rows = hand.residual(config)
    a, b = rows.jacobian, rows.target
    mass = inertia(panda, config.q)
    weighted = np.linalg.solve(mass, a.T)
    least_energy = weighted @ np.linalg.solve(a @ weighted, b)
    least_norm = np.linalg.pinv(a) @ b
    for regulariser, expected, other, within in [
        (qpik.KineticEnergyTask(panda, cost=3e-3), least_energy, least_norm, 1e-4),
        (qpik.DampingTask(panda, cost=3e-3), least_norm, least_energy, 1e-3),
    ]:
        step = qpik.step(config, [hand, regulariser], 0.01, damping=0.0)
        assert isinstance(step.computed, qpik.compiled.CompiledStep)
        size = np.abs(expected).max()
        np.testing.assert_allclose(step.dq, expected, rtol=0, atol=within * size)
        assert np.abs(step.dq - other).max() > 0.2 * size, "the two steps differ"
        if expected is least_energy:
            assert step.dq @ mass @ step.dq < least_norm @ mass @ least_norm


def test_the_cost_is_one_scalar(panda: mujoco.MjModel) -> None:
    with pytest.raises(qpik.InvalidParameter, match="cost must be a scalar"):
        qpik.KineticEnergyTask(panda, cost=np.ones(panda.nv))
    with pytest.raises(qpik.InvalidParameter, match="cost must be >= 0"):
        qpik.KineticEnergyTask(panda, cost=-1.0)
