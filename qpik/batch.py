"""solve_many(): N independent solves, checked once, run in the core over threads."""

from __future__ import annotations

import copy
import inspect
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from ._util.validate import count, finite_array, random_seed
from .compiled import compiled_solve_many
from .configuration import Configuration
from .exceptions import InvalidParameter, InvalidShape, QpikError
from .limits.limit import Limit
from .solve import SolveSetup, solve, solve_setup
from .step import check_configuration, check_items
from .tasks.task import Task

T = TypeVar("T")


@dataclass(frozen=True)
class BatchSolution:
    """What :func:`solve_many` found, solve ``i`` in row ``i`` of each array.

    Attributes:
        q: ``(N, nq)`` each solve's final configuration (:attr:`qpik.SolveResult.q`).
        converged: ``(N,)`` whether each met its tolerances.
        iterations: ``(N,)`` steps of each returned attempt.
        position_error: ``(N,)`` the largest position goal error [m] at ``q``.
        orientation_error: ``(N,)`` the largest orientation goal error [rad] at ``q``.
        time: ``(N,)`` wall time of each solve [s].
    """

    q: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    time: np.ndarray

    def __len__(self) -> int:
        return len(self.q)


def solve_many(
    config: Configuration,
    tasks: Sequence[Task],
    targets: Mapping[Task, npt.ArrayLike],
    limits: Sequence[Limit] = (),
    *,
    starts: npt.ArrayLike | None = None,
    seeds: npt.ArrayLike | None = None,
    threads: int | None = None,
    **solve_options: Any,
) -> BatchSolution:
    """N independent :func:`qpik.solve` calls, each with its own targets, start and seed.

    Solve ``i`` sets each task in ``targets`` to its ``i``-th target, starts from ``starts[i]``
    and draws its restarts from ``np.random.default_rng(seeds[i])``; every answer is the one
    ``qpik.solve(config, tasks, limits, seed=seeds[i], **solve_options)`` gives from there, bit
    for bit, whatever ``threads`` is. Neither ``config`` nor the tasks change: the solves run on
    copies. Every input is checked before the first solve, so a bad one raises before any work.

    Where :func:`qpik.solve` takes the compiled path (built-in tasks and limits, "qp" and
    "daqp"), the whole batch runs in the core without the GIL, on ``threads`` threads, each with
    its own copy of the configuration and its own plan; otherwise it is the loop of
    :func:`qpik.solve` calls in Python. Ctrl-C stops either within a solve or two (the core
    looks for it every 20 ms) and raises KeyboardInterrupt.

    Args:
        config: The robot; its ``q`` is every solve's start unless ``starts`` is given.
        tasks: The tasks, as for :func:`qpik.solve`.
        targets: Per task (each one of ``tasks``), ``N`` targets, each what its
            ``set_target`` takes: ``(N, 4, 4)`` poses for a :class:`PoseTask`, ``(N, 3)``
            points for a :class:`ComTask`, ``(N, nq)`` postures for a :class:`PostureTask`.
            Tasks left out keep their own target in every solve.
        limits: As for :func:`qpik.solve`.
        starts: ``(N, nq)`` start configurations, or None for ``config.q`` in every solve.
        seeds: ``(N,)`` ints >= 0 seeding each solve's restarts, or None for what ``seed=None``
            does in :func:`qpik.solve` (fresh entropy, not repeatable).
        threads: Threads of the compiled batch (at most ``N`` are used); None for
            ``os.cpu_count()``. The Python loop runs on the calling thread.
        **solve_options: :func:`qpik.solve`'s keyword options but ``seed`` and ``progress``.

    ``N`` is the length of the target arrays, or of ``starts`` or ``seeds`` without targets.

    Raises:
        InvalidParameter: a task in ``targets`` that is not in ``tasks``, no way to tell ``N``,
            a bad seed, thread count or option (the message lists the options).
        InvalidShape: target arrays, ``starts`` or ``seeds`` not of ``N`` rows of the right
            shape.
        QpikError: a target or start that :func:`qpik.solve` would refuse (NaN, not a pose, a
            zero quaternion), raised as the same class with the index of the bad one.
    """
    checked = check_batch(config, tasks, targets, limits, starts, seeds, threads, solve_options)
    if checked is None:
        return empty_solution(config.model.nq)
    batch, setup = checked
    found = compiled_solve_many(
        batch.config, batch.tasks, setup.limits, setup.options, setup.tolerance,
        (setup.max_iters, setup.restarts, setup.max_time), batch.kernel_targets, batch.starts,
        batch.seeds, batch.threads,
    )  # fmt: skip
    if found is None:
        return _loop(batch)
    errors = found["errors"]
    return BatchSolution(
        found["q"], found["converged"].astype(bool), found["iterations"].astype(int),
        errors[:, 0], errors[:, 1], found["time"],
    )  # fmt: skip


@dataclass
class Batch:
    """:func:`solve_many`'s inputs, checked. The solves run on ``config``, a copy of the user's,
    and ``tasks``, the user's with copies in place of those in the targets.

    Attributes:
        options: Every keyword option of :func:`qpik.solve` but ``seed`` and ``progress``, the
            defaults filled in.
        targets: (index in ``tasks``, ``(N, ...)`` values for its ``set_target``) per task.
        kernel_targets: (index in ``tasks``, ``(N, k)``): each target as the task's
            ``kernel_target()`` holds it, flattened.
        starts: ``(N, nq)``, quaternions normalised as :meth:`Configuration.update` does.
        seeds: N seeds, None for fresh entropy.
    """

    config: Configuration
    tasks: list[Task]
    limits: Sequence[Limit]
    options: dict[str, Any]
    targets: list[tuple[int, np.ndarray]]
    kernel_targets: list[tuple[int, np.ndarray]]
    starts: np.ndarray
    seeds: list[int | None]
    threads: int

    def __len__(self) -> int:
        return len(self.starts)

    def use(self, index: int) -> None:
        """Set the copies' targets and configuration to solve ``index``'s."""
        for task, values in self.targets:
            self.tasks[task].set_target(values[index])  # type: ignore[attr-defined]
        self.config.update(self.starts[index])


_SOLVE = inspect.signature(solve)


def check_batch(
    config: Configuration,
    tasks: Sequence[Task],
    targets: Mapping[Task, npt.ArrayLike],
    limits: Sequence[Limit],
    starts: npt.ArrayLike | None,
    seeds: npt.ArrayLike | None,
    threads: int | None,
    given_options: dict[str, Any],
) -> tuple[Batch, SolveSetup] | None:
    """Every input of :func:`solve_many` checked, before any solve, and the options as
    :func:`qpik.solve` checks them (its limits end with the trust region); None for N = 0."""
    check_configuration(config)
    check_items(tasks, Task, "tasks")
    check_items(limits, Limit, "limits")
    options = _options(given_options)
    if not isinstance(targets, Mapping):
        raise InvalidParameter(
            f"targets must be a mapping of tasks to arrays of targets, got {type(targets).__name__}"
        )
    work_tasks = list(tasks)
    given: list[tuple[int, np.ndarray]] = []
    for task, values in targets.items():
        index = next((i for i, t in enumerate(tasks) if t is task), None)
        if index is None:
            raise InvalidParameter(
                f"targets has a {type(task).__name__} that is not one of tasks: its keys must be "
                "some of the tasks given"
            )
        if not callable(getattr(task, "set_target", None)):
            raise InvalidParameter(
                f"targets has tasks[{index}], a {type(task).__name__}, which takes no target"
            )
        work_tasks[index] = copy.copy(task)
        given.append((index, np.asarray(values)))
    size = _size(given, starts, seeds)
    if threads is None:
        threads = os.cpu_count() or 1
    elif count(threads, "threads") < 1:
        raise InvalidParameter(f"threads must be an int >= 1 or None, got {threads!r}")
    if size == 0:
        return None
    kernel_targets = []
    for index, values in given:
        copied: Any = work_tasks[index]

        def kernel_target(value: object, task: Any = copied) -> np.ndarray:
            task.set_target(value)
            return np.ravel(task.kernel_target())

        what = f"target {{}} of tasks[{index}] ({type(copied).__name__})"
        flat = np.array(_each(values, kernel_target, what), dtype=float)
        kernel_targets.append((index, flat.reshape(size, -1)))
    work = copy.copy(config)
    if starts is None:
        start_rows = np.tile(config.q, (size, 1))
    else:
        start_rows = finite_array(starts, "starts", (size, config.model.nq))

        def normalised(q: np.ndarray) -> np.ndarray:
            work.update(q)
            return work.data.qpos.copy()

        start_rows = np.array(_each(start_rows, normalised, "starts[{}]"))
    seed_list: list[int | None] = [None] * size
    if seeds is not None:
        seed_list = _each(np.asarray(seeds, dtype=object), random_seed, "seeds[{}]")
    batch = Batch(
        work, work_tasks, limits, options, given, kernel_targets, start_rows, seed_list, threads
    )
    batch.use(0)  # the options checked once, as the first solve would check them
    setup = solve_setup(
        work, work_tasks, limits, options["dt"], options["damping"], options["method"],
        options["solver"], options["gamma"],
        (options["tol"], options["position_tol"], options["orientation_tol"]),
        (options["max_iters"], options["max_time"], options["restarts"], options["max_step"]),
    )  # fmt: skip
    return batch, setup


def _options(given: dict[str, Any]) -> dict[str, Any]:
    """``qpik.solve``'s keyword options as given, with its defaults for the others."""
    names = [
        name for name, parameter in _SOLVE.parameters.items()
        if parameter.kind is inspect.Parameter.KEYWORD_ONLY and name not in ("seed", "progress")
    ]  # fmt: skip
    for name in given:
        if name not in names:
            hint = " (give seeds=)" if name == "seed" else ""
            raise InvalidParameter(
                f"solve_many takes no option {name!r}{hint}; its solve options are "
                f"{', '.join(names)}"
            )
    return {name: given.get(name, _SOLVE.parameters[name].default) for name in names}


def _size(
    given: list[tuple[int, np.ndarray]],
    starts: npt.ArrayLike | None,
    seeds: npt.ArrayLike | None,
) -> int:
    """N, from the targets, else the starts, else the seeds; each must agree."""
    sizes = [(f"targets of tasks[{index}]", values) for index, values in given]
    if starts is not None:
        sizes.append(("starts", np.asarray(starts)))
    if seeds is not None:
        sizes.append(("seeds", np.asarray(seeds, dtype=object)))
    if not sizes:
        raise InvalidParameter(
            "solve_many needs N: give targets for some task, or starts, or seeds"
        )
    for name, values in sizes:
        if values.ndim == 0:
            raise InvalidShape(f"{name} must hold one entry per solve, got {values!r}")
    size = len(sizes[0][1])
    for name, values in sizes:
        if len(values) != size:
            raise InvalidShape(
                f"{name} must hold {size} entries (one per solve, as {sizes[0][0]}), "
                f"got {len(values)}"
            )
    if seeds is not None and np.asarray(seeds, dtype=object).ndim != 1:
        raise InvalidShape(f"seeds must have shape ({size},), got {np.shape(seeds)}")
    return size


def _each(values: Iterable[Any], check: Callable[[Any], T], what: str) -> list[T]:
    """``check`` of each value; a :class:`QpikError` raised again as its own class, its message
    naming the entry (``what.format(index)``)."""
    checked: list[T] = []
    try:
        for value in values:
            checked.append(check(value))
    except QpikError as error:
        try:
            renamed = type(error)(f"{what.format(len(checked))}: {error}")
        except TypeError:  # a class with another constructor: raised as it is
            raise error from None
        raise renamed from error
    return checked


def _loop(batch: Batch) -> BatchSolution:
    """The reference path: :func:`qpik.solve` on each solve's targets, start and seed."""
    size, nq = len(batch), batch.config.model.nq
    q = np.empty((size, nq))
    converged = np.empty(size, dtype=bool)
    iterations = np.empty(size, dtype=int)
    errors = np.empty((size, 2))
    times = np.empty(size)
    for i in range(size):
        batch.use(i)
        start = time.perf_counter()
        found = solve(batch.config, batch.tasks, batch.limits, seed=batch.seeds[i], **batch.options)
        times[i] = time.perf_counter() - start
        q[i], converged[i], iterations[i] = found.q, found.converged, found.iterations
        errors[i] = found.error_history[-1]
    return BatchSolution(q, converged, iterations, errors[:, 0], errors[:, 1], times)


def empty_solution(nq: int) -> BatchSolution:
    """The answer to no solves."""
    return BatchSolution(
        np.empty((0, nq)), np.empty(0, dtype=bool), np.empty(0, dtype=int), np.empty(0),
        np.empty(0), np.empty(0),
    )  # fmt: skip
