"""The smoothing experiments of LowAccelerationTask and AccelerationLimit, which the tests run
short and benchmarks/acceleration.py runs at full length."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

import qpik
from qpik.solve import random_configuration

DT = 0.01
NOISE = 0.005
"""The targets' noise: a Gaussian of this deviation [m] on each axis, drawn every step."""


class Tracking(NamedTuple):
    """A hand's run after noisy targets.

    Attributes:
        acceleration_p95: The 95th percentile of the joints' |Δq_k − Δq_{k−1}| / dt² [rad/s²]
            (the hinges, from the second step).
        error: The mean distance [m] of the hand to the target it was given, after each step.
        clean_error: Likewise to the target without its noise.
    """

    acceleration_p95: float
    error: float
    clean_error: float


def noisy_hand(steps: int, cost: float | None, seed: int = 0) -> Tracking:
    """The humanoid's right hand after a 5 cm circle at 0.5 Hz with :data:`NOISE` on each target,
    its feet held, at a gain of 0.2, with a ``LowAccelerationTask(model, cost)`` (None: without)."""
    model = qpik.load_robot("humanoid")
    rng = np.random.default_rng(seed)
    config = qpik.Configuration(model)
    feet = [
        qpik.PoseTask(foot, "site", position_cost=10.0, orientation_cost=10.0)
        for foot in ("left_foot", "right_foot")
    ]
    for foot in feet:
        foot.set_target(config.frame_pose(foot.frame, "site"))
    hand = qpik.PoseTask("right_hand", "site", position_cost=1.0, orientation_cost=0.0, gain=0.2)
    posture = qpik.PostureTask(model, cost=1e-3)
    posture.set_target(config.q)
    tasks: list[qpik.Task] = [*feet, hand, posture]
    if cost is not None:
        tasks.append(qpik.LowAccelerationTask(model, cost=cost))
    limits = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    home = config.frame_pose("right_hand", "site")[:3, 3].copy()
    hinges = np.arange(6, model.nv)  # after the floating base
    steps_taken, errors, clean_errors = [], [], []
    for k in range(steps):
        phase = 2 * np.pi * 0.5 * k * DT
        clean = home + np.array([0.15, 0.05 * np.sin(phase), 0.05 * (1 - np.cos(phase))])
        noisy = clean + rng.normal(scale=NOISE, size=3)
        hand.set_target(qpik.pose(noisy))
        result = qpik.step(config, tasks, DT, limits=limits)
        config.integrate(result.dq)
        steps_taken.append(result.dq[hinges])
        position = config.frame_pose("right_hand", "site")[:3, 3]
        errors.append(np.linalg.norm(position - noisy))
        clean_errors.append(np.linalg.norm(position - clean))
    acceleration = np.abs(np.diff(steps_taken, axis=0)) / DT**2
    return Tracking(
        float(np.percentile(acceleration, 95)),
        float(np.mean(errors)),
        float(np.mean(clean_errors)),
    )


class AccelerationSoak(NamedTuple):
    """What :func:`acceleration_soak` found.

    Attributes:
        robot: The bundled robot.
        steps: Steps taken.
        refusals: Steps that raised :class:`qpik.NoSolutionFound`.
        excess: The largest |Δq_k − Δq_{k−1}| − a dt² [rad] on a DOF whose bound was not relaxed.
        relaxed_steps: Steps with a relaxed DOF (its bound wider than 2 a dt²).
        relaxed_dofs: Relaxed DOFs, over all steps.
        pinned: The largest distance [rad] of a relaxed DOF's step from the point its box was
            relaxed to (the other limits' box's nearest point: lower = upper there).
        other_violation: The largest range or speed violation [rad] of the position and velocity
            limits.
        compiled: Steps on the compiled path.
    """

    robot: str
    steps: int
    refusals: int
    excess: float
    relaxed_steps: int
    relaxed_dofs: int
    pinned: float
    other_violation: float
    compiled: int


def acceleration_soak(
    robot: str,
    steps: int,
    max_acceleration: float = 20.0,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
) -> AccelerationSoak:
    """``steps`` steps of the robot's site "ee" (or right hand) toward a random target drawn every
    100 steps, with position, velocity and ``AccelerationLimit(model, max_acceleration)``."""
    model = qpik.load_robot(robot)
    rng = np.random.default_rng(seed)
    config, probe = qpik.Configuration(model), qpik.Configuration(model)
    site = "ee" if robot != "humanoid" else "right_hand"
    reacher = qpik.PoseTask(site, "site", gain=0.5)
    posture = qpik.PostureTask(model, cost=1e-2)
    posture.set_target(config.q)
    position, velocity = qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)
    acceleration = qpik.AccelerationLimit(model, max_acceleration)
    limits = [position, velocity, acceleration]
    reach = acceleration.max_acceleration * DT * DT
    dofs = acceleration.dofs
    refusals = relaxed_steps = relaxed_dofs = compiled = 0
    excess = pinned = other = 0.0
    for k in range(steps):
        if k % 100 == 0:
            probe.update(random_configuration(model, rng))
            reacher.set_target(probe.frame_pose(site, "site"))
        previous = config.previous_dq
        try:
            result = qpik.step(config, [reacher, posture], DT, limits=limits)
        except qpik.NoSolutionFound:
            refusals += 1
            continue
        compiled += isinstance(result.computed, qpik.compiled.CompiledStep)
        if previous is not None:
            box = result.problem.bounds[limits.index(acceleration)]
            assert box is not None
            relaxed = box.upper - box.lower > 2 * reach * (1 + 1e-12)
            change = np.abs(result.dq[dofs] - previous[dofs]) - reach
            excess = max(excess, float(change[~relaxed].max(initial=0.0)))
            relaxed_steps += int(relaxed.any())
            relaxed_dofs += int(relaxed.sum())
            held = dofs[relaxed]
            gap = np.abs(result.dq[held] - result.problem.upper[held])
            gap = np.maximum(gap, result.problem.upper[held] - result.problem.lower[held])
            pinned = max(pinned, float(gap.max(initial=0.0)))
        other = max(other, velocity.speed_violation(result.dq, DT))
        config.integrate(result.dq)
        other = max(other, position.range_violation(config.q))
        if progress is not None:
            progress(k + 1)
    return AccelerationSoak(
        robot, steps, refusals, excess, relaxed_steps, relaxed_dofs, pinned, other, compiled
    )
