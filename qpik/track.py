"""track(): follow a trajectory of targets frame by frame, and what it recorded."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from ._util.validate import count
from .compiled import compiled_track, eligible
from .configuration import Configuration
from .exceptions import (
    InvalidParameter,
    InvalidShape,
    InvalidTarget,
    NonFiniteValue,
    NoSolutionFound,
)
from .limits.limit import Limit
from .qp.damping import AdaptiveDamping
from .qp.types import StepOptions
from .step import Method, check_configuration, check_items, step, step_options, step_with
from .tasks.task import Task


@dataclass(frozen=True, eq=False, slots=True)
class Trajectory:
    """What :func:`track` recorded, one row per frame (``T`` frames).

    Attributes:
        q: The configuration after each frame ``(T, nq)``.
        dq: The displacement of each frame's last step ``(T, nv)``.
        errors: Each task's error norm :math:`\\|e(q)\\|` (unweighted, every row) after each
            frame ``(T,)``, by the task's index in ``tasks``.
        limit_names: The limits' names (:attr:`Limit.name`), each once, in the order given.
        bound: Whether a limit of that name bound in any step of the frame ``(T, len(limit_names))``
            (:attr:`StepResult.active` not empty for it).
    """

    q: np.ndarray
    dq: np.ndarray
    errors: dict[int, np.ndarray]
    limit_names: tuple[str, ...]
    bound: np.ndarray

    def __len__(self) -> int:
        return len(self.q)

    @property
    def active(self) -> tuple[tuple[str, ...], ...]:
        """Per frame, the names of the limits that bound in it (in :attr:`limit_names`' order)."""
        names = self.limit_names
        return tuple(tuple(names[j] for j in np.flatnonzero(row)) for row in self.bound)


def track(
    config: Configuration,
    tasks: Sequence[Task],
    targets: Mapping[Task, npt.ArrayLike],
    limits: Sequence[Limit] = (),
    *,
    dt: float,
    steps_per_frame: int = 1,
    damping: float | Literal["adaptive"] | AdaptiveDamping = 1e-2,
    method: Method = "qp",
    solver: str = "daqp",
    gamma: float | None = None,
) -> Trajectory:
    """Follow ``targets`` frame by frame: at each frame, set every mapped task's target to its
    row, then take ``steps_per_frame`` steps (:func:`qpik.step`), each integrated into ``config``.

    The same as the Python loop ::

        for frame in range(T):
            for task, rows in targets.items():
                task.set_target(rows[frame])
            for _ in range(steps_per_frame):
                config.integrate(qpik.step(config, tasks, dt, limits, damping=damping).dq)

    and where the compiled core takes the tasks and limits (:func:`qpik.compiled.eligible`)
    the whole loop runs in it, the GIL released, to the same numbers (1e-12). Every row is
    checked before anything moves. Tasks not in ``targets`` keep theirs. ``config`` ends at the
    last frame, and the mapped tasks hold the last frame's targets. Ctrl-C stops the loop within
    a frame or two (the core looks for it every 20 ms): KeyboardInterrupt, ``config`` left where
    the last frame run ended.

    Args:
        config: The configuration to move (changed in place).
        tasks: Tasks to achieve, at least one.
        targets: Task (one of ``tasks``) to its targets ``(T, ...)``, one row per frame, each
            what its ``set_target`` takes: a 4x4 pose for a :class:`PoseTask`, a point ``(3,)``
            for a :class:`ComTask`, a posture ``(nq,)`` for a :class:`PostureTask`, ...; the
            same ``T`` for every task, at least 1.
        limits: Limits every step respects.
        dt: Timestep of each step [s].
        steps_per_frame: Steps per frame, >= 1.
        damping, method, solver, gamma: As for :func:`qpik.step`.

    Raises:
        InvalidParameter: for a bad ``config``, task, limit, option, ``steps_per_frame``, or a
            ``targets`` key that is not one of ``tasks`` or takes no target.
        InvalidShape, NonFiniteValue, InvalidTarget: for targets of different lengths, or a
            row its task's ``set_target`` rejects; the message names the task and the row.
        NoSolutionFound: if a step has no solution; its status names the frame.
    """
    check_configuration(config)
    check_items(tasks, Task, "tasks")
    check_items(limits, Limit, "limits")
    options = step_options(dt, damping, method, solver, gamma)
    if count(steps_per_frame, "steps_per_frame") < 1:
        raise InvalidParameter(f"steps_per_frame must be >= 1, got {steps_per_frame}")
    compiled = eligible(tasks, limits, method, solver)
    rows, kernel = _checked_targets(tasks, targets, compiled)
    frames = len(next(iter(rows.values())))
    for task, values in rows.items():
        task.set_target(values[0])  # type: ignore[attr-defined]
    names = tuple(dict.fromkeys(limit.name for limit in limits))
    fast = None
    if compiled:
        fast = compiled_track(
            config,
            tasks,
            limits,
            options,
            kernel,
            frames,
            steps_per_frame,
            lambda frame: _retry(config, tasks, limits, options, rows, frame),
        )
    if fast is None:
        trajectory = _loop(config, tasks, limits, options, rows, frames, steps_per_frame, names)
    else:
        bound = np.zeros((frames, len(names)), dtype=bool)
        for i, limit in enumerate(limits):
            bound[:, names.index(limit.name)] |= fast["bound"][:, i]
        errors = fast["errors"]
        trajectory = Trajectory(
            fast["q"], fast["dq"], {i: errors[:, i] for i in range(len(tasks))}, names, bound
        )
    for task, values in rows.items():
        task.set_target(values[-1])  # type: ignore[attr-defined]
    return trajectory


def _checked_targets(
    tasks: Sequence[Task], targets: Mapping[Task, npt.ArrayLike], compiled: bool
) -> tuple[dict[Task, np.ndarray], list[tuple[int, np.ndarray]]]:
    """Each mapped task's rows as a float array, every row checked by a copy of the task's own
    ``set_target`` (the task itself is not touched); if ``compiled``, also each one's index and
    kernel targets ``(T, size)``: its ``kernel_target()`` after each row."""
    if not isinstance(targets, Mapping) or not targets:
        raise InvalidParameter(
            f"targets must be a non-empty mapping of task to its targets (T, ...), got {targets!r}"
        )
    checked: dict[Task, np.ndarray] = {}
    kernel: list[tuple[int, np.ndarray]] = []
    frames = None
    for task, given in targets.items():
        if not any(t is task for t in tasks):
            raise InvalidParameter(f"targets holds {task!r}, which is not one of the tasks")
        if not callable(getattr(task, "set_target", None)):
            raise InvalidParameter(f"targets holds {task!r}, which takes no target")
        index = next(i for i, t in enumerate(tasks) if t is task)
        name = f"the targets of {type(task).__name__} (tasks[{index}])"
        try:
            rows = np.ascontiguousarray(given, dtype=float)
        except (TypeError, ValueError) as error:
            raise InvalidShape(f"{name} must be a numeric array (T, ...), got {given!r}") from error
        if rows.ndim == 0 or len(rows) == 0:
            raise InvalidShape(f"{name} must hold one row per frame, at least one; got {given!r}")
        if frames is None:
            frames, first = len(rows), name
        elif len(rows) != frames:
            raise InvalidShape(
                f"{name} hold {len(rows)} frames, {first} {frames}: every task needs one row per "
                "frame"
            )
        try:
            kernel_rows = task.kernel_targets(rows)
        except (InvalidShape, NonFiniteValue, InvalidTarget, InvalidParameter) as error:
            raise type(error)(f"{name}, {error}") from error
        checked[task] = rows
        if compiled:
            kernel.append((index, kernel_rows))
    return checked, kernel


def _at_frame(error: NoSolutionFound, frame: int) -> NoSolutionFound:
    return NoSolutionFound(error.problem, error.solver, f"{error.status}, at frame {frame}")


def _loop(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    options: StepOptions,
    rows: dict[Task, np.ndarray],
    frames: int,
    steps_per_frame: int,
    names: tuple[str, ...],
) -> Trajectory:
    """The reference path: the Python loop of set_target, :func:`qpik.step` and integrate."""
    model = config.model
    q, dq = np.empty((frames, model.nq)), np.empty((frames, model.nv))
    errors = np.empty((frames, len(tasks)))
    bound = np.zeros((frames, len(names)), dtype=bool)
    for frame in range(frames):
        for task, values in rows.items():
            task.set_target(values[frame])  # type: ignore[attr-defined]
        for _ in range(steps_per_frame):
            try:
                result = step(
                    config,
                    tasks,
                    options.dt,
                    limits,
                    damping=options.damping,
                    method=options.method,  # type: ignore[arg-type]
                    solver=options.solver,
                    gamma=options.gamma,
                )
            except NoSolutionFound as error:
                raise _at_frame(error, frame) from error
            config.integrate(result.dq)
            for active in result.active:
                bound[frame, names.index(active.limit)] = True
        q[frame], dq[frame] = config.data.qpos, result.dq
        errors[frame] = [np.linalg.norm(task.error(config)) for task in tasks]
    return Trajectory(q, dq, {i: errors[:, i] for i in range(len(tasks))}, names, bound)


def _retry(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    options: StepOptions,
    rows: dict[Task, np.ndarray],
    frame: int,
) -> list[bool]:
    """A step of frame ``frame`` that the core's DAQP did not solve, stepped and integrated as
    :func:`qpik.step` takes it then (in Python); whether each limit bound."""
    for task, values in rows.items():
        task.set_target(values[frame])  # type: ignore[attr-defined]
    try:
        result = step_with(config, tasks, limits, options)
    except NoSolutionFound as error:
        raise _at_frame(error, frame) from error
    config.integrate(result.dq)
    bound = {active.limit for active in result.active}
    return [limit.name in bound for limit in limits]
