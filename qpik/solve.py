"""solve(): iterate steps to convergence, with random restarts, a trust region and a deadline."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Literal, NamedTuple

import mujoco
import numpy as np

from ._util.compatibility import check_same_model
from ._util.validate import count, positive, random_seed
from .compiled import compiled_solve, trust_region
from .configuration import Configuration
from .exceptions import InvalidParameter, NoSolutionFound
from .joints import scalar_joints
from .limits.limit import Limit
from .qp.damping import AdaptiveDamping
from .qp.types import StepOptions
from .step import (
    Method,
    StepResult,
    check_configuration,
    check_items,
    compiled_result,
    step_options,
    step_with,
)
from .tasks.task import Task

Progress = Callable[[int, tuple[float, float]], None]
"""``progress(iterations, errors)``: called after every step of :func:`solve` with the steps
taken so far by all attempts together and the goal errors after this step, (position [m],
orientation [rad]) as in :attr:`SolveResult.error_history`."""


class SolveResult(NamedTuple):
    """What :func:`solve` found.

    Attributes:
        q: Final configuration ``(nq,)``.
        converged: Whether every pose task (and base heading task) met its tolerances.
        iterations: Steps taken by the returned attempt.
        error_history: ``(iterations + 1, 2)``: the largest position error [m] and orientation
            error [rad] over the pose tasks (and base heading tasks), before each step and after
            the last.
        trajectory: ``(iterations + 1, nq)`` configurations visited, the start first.
        displacements: ``(iterations, nv)`` the steps ``dq`` taken.
        steps: The :class:`StepResult` of each step, with its problem and binding limits.
        step_times: ``(iterations,)`` wall time of each :func:`step` call [s].
        attempts: Attempts made: the first and its restarts.
        total_iterations: Steps taken by all attempts together (at most ``max_iters``).
        failed_attempts: Attempts that ended on a step whose QP has no solution
            (:class:`NoSolutionFound`: infeasible, such as collision rows that push apart
            opposite ways, or refused).

    The arrays and ``steps`` hold the returned (best) attempt.
    """

    q: np.ndarray
    converged: bool
    iterations: int
    error_history: np.ndarray
    trajectory: np.ndarray
    displacements: np.ndarray
    steps: tuple[StepResult, ...]
    step_times: np.ndarray
    attempts: int = 1
    total_iterations: int = 0
    failed_attempts: int = 0


def solve(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit] = (),
    *,
    dt: float = 0.01,
    damping: float | Literal["adaptive"] | AdaptiveDamping = 5e-3,
    method: Method = "qp",
    solver: str = "daqp",
    tol: float = 1e-5,
    position_tol: float | None = None,
    orientation_tol: float | None = None,
    max_iters: int | None = None,
    max_time: float | None = None,
    restarts: int | None = None,
    seed: int | None = None,
    max_step: float | None = 0.5,
    gamma: float | None = None,
    progress: Progress | None = None,
) -> SolveResult:
    """Iterate :func:`step` and :meth:`Configuration.integrate` until the pose tasks converge.

    The first attempt starts from ``config``; each restart from a configuration drawn
    uniformly inside the joint ranges (``model.jnt_range`` as it is at the call) by
    ``np.random.default_rng(seed)``. With restarts, an
    attempt that stalls (its error, relative to the tolerance, falls by less than a factor
    :data:`STALL_FACTOR` over :data:`STALL_ITERS` steps) gives way to the next one. An attempt
    whose step has no solution (the QP infeasible or refused, which :func:`step` raises as
    :class:`NoSolutionFound`) ends there, failed, and the next restart goes on; its steps so far
    count as any stalled attempt's. The best attempt is returned, with ``converged=False`` when
    none met the tolerances; ``config`` ends at its configuration. Under the QP with a
    :class:`JointPositionLimit`, every configuration visited, and so the one returned, is
    within the joint ranges.

    Args:
        tol: Tolerance on the position [m] and orientation [rad] errors of every pose task.
        position_tol: Position tolerance [m], overriding ``tol``.
        orientation_tol: Orientation tolerance [rad], overriding ``tol``.
        max_iters: Most steps to take in all attempts together; None for 10000 with a
            ``max_time``, 1000 without.
        max_time: Wall-time budget [s] for all attempts together, or None. Results then
            depend on the machine's speed; with ``max_iters`` alone they are repeatable.
        restarts: Most restarts from random configurations after the first attempt; None for
            as many as the budget allows (1000) with a ``max_time``, none without.
        seed: Seed of the random restarts.
        max_step: A trust region: at most this much [rad or m] per hinge and slide joint and
            step, on top of ``limits`` (a :class:`JointVelocityLimit` of ``max_step / dt``),
            or None. Full Newton steps from far seeds wander into joint-limit traps; 0.5 rad
            suits arms solving for far targets.
        progress: Called after every step, or None (see :data:`Progress`).

    With a time budget, the defaults make a global position-IK solver
    (``benchmarks/solve_rate.py``: the TRAC-IK protocol is ``solve(config, [pose],
    limits=[JointPositionLimit(model)], tol=1e-5, max_time=0.005, seed=i)`` with nothing else
    given): damping 5e-3, a 0.5 rad trust region, and as many restarts as the budget allows.
    Without one, ``solve`` descends from ``config`` alone and repeatably (no restarts unless
    asked for); ``max_step=None`` takes full steps. The other arguments are those of
    :func:`step`. Convergence is judged by every task's :meth:`Task.goal_error`, which counts
    only the components a built-in task weighs (cost > 0); tasks without a goal (posture,
    damping) shape the path but are not goals.
    """
    setup = solve_setup(
        config, tasks, limits, dt, damping, method, solver, gamma,
        (tol, position_tol, orientation_tol), (max_iters, max_time, restarts, max_step),
    )  # fmt: skip
    options, goals, tolerance, max_iters, restarts, limits = setup[:6]
    seed = random_seed(seed)
    deadline = np.inf if max_time is None else time.perf_counter() + setup.max_time
    if progress is None:
        found = compiled_solve(
            config, tasks, limits, dt, damping, tolerance, max_iters, deadline, restarts, seed,
            method, solver,
        )  # fmt: skip
        if found is not None:
            return SolveResult(
                q=found.q,
                converged=found.converged,
                iterations=found.iterations,
                error_history=found.error_history,
                trajectory=found.trajectory,
                displacements=found.displacements,
                steps=found.steps.as_results(  # type: ignore[arg-type]
                    lambda compiled: compiled_result(config, compiled, method, solver)
                ),
                step_times=found.step_times,
                attempts=found.attempts,
                total_iterations=found.total_iterations,
                failed_attempts=found.failed_attempts,
            )
    attempts = _Attempts(config, tasks, limits, options, goals, tolerance, deadline, progress)
    return attempts.run(max_iters, restarts, np.random.default_rng(seed))


class SolveSetup(NamedTuple):
    """:func:`solve`'s arguments checked, with their defaults: what every solve of a batch
    shares (:func:`qpik.solve_many`).

    Attributes:
        options: The step's options.
        goals: The tasks with a goal, which judge convergence.
        tolerance: (position [m], orientation [rad]).
        max_iters: Most steps in all attempts together.
        restarts: Most restarts.
        limits: The limits, the trust region last.
        max_time: The wall-time budget [s] of one solve, ``inf`` for none.
    """

    options: StepOptions
    goals: list[Task]
    tolerance: tuple[float, float]
    max_iters: int
    restarts: int
    limits: Sequence[Limit]
    max_time: float


def solve_setup(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    dt: float,
    damping: float | Literal["adaptive"] | AdaptiveDamping,
    method: Method,
    solver: str,
    gamma: float | None,
    tolerances: tuple[float, float | None, float | None],
    budget: tuple[int | None, float | None, int | None, float | None],
) -> SolveSetup:
    """Check :func:`solve`'s arguments (``tolerances``: tol, position_tol, orientation_tol;
    ``budget``: max_iters, max_time, restarts, max_step) as it does, and warn where ``config``
    is outside its ranges."""
    options = step_options(dt, damping, method, solver, gamma)
    check_configuration(config)
    check_items(tasks, Task, "tasks")
    check_items(limits, Limit, "limits")
    config.warn_outside_ranges(stacklevel=3)
    check_same_model(config.model, tasks, limits)
    goals = [task for task in tasks if task.goal_error(config) is not None]
    if not goals:
        raise InvalidParameter(
            "solve needs a task with a goal to judge convergence (a task whose goal_error is "
            "not None, such as a PoseTask)"
        )
    tol, position_tol, orientation_tol = tolerances
    tolerance = (
        positive(tol if position_tol is None else position_tol, "position_tol"),
        positive(tol if orientation_tol is None else orientation_tol, "orientation_tol"),
    )
    max_iters, max_time, restarts, max_step = budget
    max_iters, restarts = _budget(max_time, max_iters, restarts)
    if max_step is not None:  # one limit object per (model, speed): a compiled plan is kept
        limits = [*limits, trust_region(config.model, positive(max_step, "max_step") / dt)]
    time_budget = np.inf if max_time is None else positive(max_time, "max_time")
    return SolveSetup(options, goals, tolerance, max_iters, restarts, limits, time_budget)


def _budget(max_time: float | None, max_iters: int | None, restarts: int | None) -> tuple[int, int]:
    """``max_iters`` and ``restarts`` with their defaults (by whether there is a time budget),
    checked."""
    budgeted = max_time is not None
    if max_iters is None:
        max_iters = 10_000 if budgeted else 1000
    if restarts is None:
        restarts = 1000 if budgeted else 0
    return count(max_iters, "max_iters"), count(restarts, "restarts")


class _Attempts(NamedTuple):
    """The Python loop of :func:`solve`: attempts from ``config`` and random restarts."""

    config: Configuration
    tasks: Sequence[Task]
    limits: Sequence[Limit]
    options: StepOptions
    goals: list[Task]
    tolerance: tuple[float, float]
    deadline: float
    progress: Progress | None

    def run(self, max_iters: int, restarts: int, rng: np.random.Generator) -> SolveResult:
        """Descend, restarting while attempts stall and the budget lasts; the best attempt."""
        config = self.config
        best: _Attempt | None = None
        budget = max_iters
        failed = 0
        for attempt in range(restarts + 1):
            if attempt:
                config.update(random_configuration(config.model, rng))
            run = _attempt(
                config,
                self.tasks,
                self.limits,
                self.options,
                self.goals,
                self.tolerance,
                (max_iters - budget, budget),
                self.deadline,
                restarts > attempt,
                self.progress,
            )
            budget -= len(run.steps)
            failed += run.failed
            if best is None or run.score < best.score:
                best = run
            if best.score <= 1.0 or budget <= 0 or time.perf_counter() >= self.deadline:
                break
        assert best is not None
        config.update(best.trajectory[-1])
        return SolveResult(
            q=config.q,
            converged=best.score <= 1.0,
            iterations=len(best.steps),
            error_history=np.array(best.history),
            trajectory=np.array(best.trajectory),
            displacements=np.array([s.dq for s in best.steps]).reshape(
                len(best.steps), config.model.nv
            ),
            steps=tuple(best.steps),
            step_times=np.array(best.times),
            attempts=attempt + 1,
            total_iterations=max_iters - budget,
            failed_attempts=failed,
        )


STALL_ITERS = 20
"""Window [steps] over which a restartable attempt must make progress."""

STALL_FACTOR = 2.0
"""Least factor by which its error must fall over :data:`STALL_ITERS` steps."""


class _Attempt(NamedTuple):
    score: float
    history: list[tuple[float, float]]
    trajectory: list[np.ndarray]
    steps: list[StepResult]
    times: list[float]
    failed: bool  # ended on a step without a solution


def _attempt(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    options: StepOptions,
    goals: list[Task],
    tolerance: tuple[float, float],
    iterations: tuple[int, int],
    deadline: float,
    may_stall: bool,
    progress: Progress | None,
) -> _Attempt:
    """Descend from ``config`` until converged, out of budget or time, stalled, or failed (a
    step without a solution, not taken).

    ``iterations`` is (steps the earlier attempts took, steps left to this one)."""
    done, budget = iterations
    history = [goal_errors(config, goals)]
    position_tol, orientation_tol = tolerance

    def score(errors: tuple[float, float]) -> float:
        return max(errors[0] / position_tol, errors[1] / orientation_tol)

    trajectory = [config.q]
    steps: list[StepResult] = []
    times: list[float] = []
    scores = [score(history[-1])]
    while scores[-1] > 1.0 and len(steps) < budget and time.perf_counter() < deadline:
        if may_stall and len(scores) > STALL_ITERS:
            if scores[-1] * STALL_FACTOR > scores[-1 - STALL_ITERS]:
                break
        start = time.perf_counter()
        try:
            result = step_with(config, tasks, limits, options)
        except NoSolutionFound:
            return _Attempt(scores[-1], history, trajectory, steps, times, True)
        times.append(time.perf_counter() - start)
        config.integrate(result.dq)
        steps.append(result)
        history.append(goal_errors(config, goals))
        trajectory.append(config.q)
        scores.append(score(history[-1]))
        if progress is not None:
            progress(done + len(steps), history[-1])
    return _Attempt(scores[-1], history, trajectory, steps, times, False)


def random_configuration(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    """``model.qpos0`` with every limited hinge and slide joint drawn uniformly in its range."""
    q = model.qpos0.copy()
    for joint in scalar_joints(model):
        if model.jnt_limited[joint]:
            low, high = model.jnt_range[joint]
            q[model.jnt_qposadr[joint]] = rng.uniform(low, high)
    return q


def goal_errors(config: Configuration, goals: Sequence[Task]) -> tuple[float, float]:
    """Largest position [m] and orientation [rad] goal error over ``goals``
    (:meth:`Task.goal_error`); tasks without a goal count as 0."""
    position = orientation = 0.0
    for goal in goals:
        errors = goal.goal_error(config)
        if errors is not None:
            position, orientation = max(position, errors[0]), max(orientation, errors[1])
    return position, orientation
