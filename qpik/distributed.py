"""Batches and trajectories over a Ray cluster: :func:`solve_many` and :func:`track_many` split
the work into chunks, each run by a worker with the compiled batch on its own threads.

Ray is optional (``pip install "qpik[ray]"``) and imported only when a call needs it.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ._util.validate import count
from .batch import BatchSolution, check_batch, empty_solution
from .batch import solve_many as local_solve_many
from .configuration import Configuration
from .exceptions import ChunkFailed, InvalidParameter, MissingDependency
from .limits.limit import Limit
from .step import step_options
from .tasks.task import Task
from .track import Trajectory, track

RAY_EXTRA = 'pip install "qpik[ray]"'

CHUNKS_PER_SLOT = 4
"""Chunks per worker slot when ``chunk_size`` is not given: enough for the fast workers to take
over the slow ones' share, few enough that each chunk's overhead (a few ms) stays small."""

Progress = Callable[[int, int], None]
"""``progress(done, total)``: called as chunks finish, with the items done so far and in all."""


class ChunkFailure(NamedTuple):
    """A chunk of work that failed.

    Attributes:
        chunk: The chunk's number, from 0 in input order.
        indices: ``(n,)`` the input indices of its items.
        error: What it raised: ``"Type: message"``, an exception in qpik's code or Ray's (a
            worker that died, a node lost).
    """

    chunk: int
    indices: np.ndarray
    error: str


class DistributedSolution(NamedTuple):
    """What :func:`solve_many` found.

    Attributes:
        solution: The :class:`qpik.BatchSolution` of the items of every chunk that succeeded,
            in input order: all ``N`` when none failed, then equal to the local call's.
        indices: ``(M,)`` the input index of each row of ``solution``.
        failures: The chunks that failed, by number, with their errors.
    """

    solution: BatchSolution
    indices: np.ndarray
    failures: tuple[ChunkFailure, ...]

    def result(self) -> BatchSolution:
        """The solution of all items.

        Raises:
            ChunkFailed: if a chunk failed; the message names each with its items and error.
        """
        check_failures(self.failures)
        return self.solution


class DistributedTracks(NamedTuple):
    """What :func:`track_many` found.

    Attributes:
        trajectories: The :class:`qpik.Trajectory` of each track of every chunk that
            succeeded, in input order.
        indices: ``(M,)`` the input index of each of ``trajectories``.
        failures: The chunks that failed, by number, with their errors.
    """

    trajectories: tuple[Trajectory, ...]
    indices: np.ndarray
    failures: tuple[ChunkFailure, ...]

    def result(self) -> tuple[Trajectory, ...]:
        """The trajectories of all tracks.

        Raises:
            ChunkFailed: if a chunk failed; the message names each with its items and error.
        """
        check_failures(self.failures)
        return self.trajectories


def solve_many(
    config: Configuration,
    tasks: Sequence[Task],
    targets: Mapping[Task, npt.ArrayLike],
    limits: Sequence[Limit] = (),
    *,
    starts: npt.ArrayLike | None = None,
    seeds: npt.ArrayLike | None = None,
    address: str | None = None,
    chunk_size: int | None = None,
    threads_per_worker: int | None = None,
    progress: Progress | None = None,
    **solve_options: Any,
) -> DistributedSolution:
    """:func:`qpik.solve_many` over a Ray cluster: the ``N`` items in chunks of ``chunk_size``,
    each solved by a worker's :func:`qpik.solve_many` on ``threads_per_worker`` threads.

    Each item gets the start and seed it would get locally, so the rows are those of the local
    call, in input order. The configuration, tasks, limits and options travel once to each
    node (``ray.put``); each chunk carries its slice of the targets, starts and seeds. A chunk
    that fails (an exception in a worker, a worker or node lost) is reported by number with its
    error in :attr:`DistributedSolution.failures`; the other chunks' rows are kept.

    Args:
        address: The cluster: None for the one this process is connected to (``ray.init``
            called before), else what ``ray.init()`` finds (``RAY_ADDRESS``) or a new local
            one; ``"auto"`` for the cluster this machine is a node of (``ray start``);
            ``"ray://HOST:10001"`` for a remote one through Ray Client.
        chunk_size: Items per chunk (None: enough chunks for :data:`CHUNKS_PER_SLOT` per
            worker slot).
        threads_per_worker: Threads of each chunk's batch, and the CPUs Ray reserves for it
            (None: 1, one chunk per CPU). It takes the place of :func:`qpik.solve_many`'s
            ``threads``.
        progress: Called as chunks finish (see :data:`Progress`), or None.

    The other arguments are :func:`qpik.solve_many`'s. ``config`` is not moved.

    Every input is checked here first, by the checks of :func:`qpik.solve_many`, so a bad
    one raises what the local call raises, before any chunk is sent.

    Raises:
        MissingDependency: if Ray is not installed.
        QpikError: what :func:`qpik.solve_many` raises for the same inputs.
    """
    if "threads" in solve_options:
        raise InvalidParameter(
            "distributed.solve_many takes threads_per_worker (the threads of each chunk's "
            "batch), not threads"
        )
    threads = worker_threads(threads_per_worker)
    checked = check_batch(config, tasks, targets, limits, starts, seeds, threads, solve_options)
    if checked is None:
        return DistributedSolution(empty_solution(config.model.nq), np.zeros(0, int), ())
    batch = checked[0]
    ray = import_ray()
    chunks = chunk_bounds(len(batch), chunk_size, threads, ray, address)
    problem = ray.put((config, tuple(tasks), tuple(limits), solve_options))
    remote = ray.remote(solve_chunk).options(num_cpus=threads)
    refs = [
        remote.remote(
            problem,
            {i: values[start:stop] for i, values in batch.targets},
            batch.starts[start:stop],
            np.array(batch.seeds[start:stop], dtype=object),
            threads,
        )
        for start, stop in chunks
    ]
    outcomes, failures = gather(ray, refs, chunks, progress, len(batch))
    kept = sorted(outcomes)
    parts = [outcomes[number] for number in kept] or [empty_solution(config.model.nq)]
    solution = BatchSolution(
        **{
            field.name: np.concatenate([getattr(part, field.name) for part in parts])
            for field in dataclasses.fields(BatchSolution)
        }
    )
    return DistributedSolution(solution, chunk_indices(chunks, kept), failures)


def track_many(
    config: Configuration,
    tasks: Sequence[Task],
    targets: Sequence[Mapping[Task, npt.ArrayLike]],
    limits: Sequence[Limit] = (),
    *,
    dt: float,
    steps_per_frame: int = 1,
    address: str | None = None,
    chunk_size: int | None = None,
    threads_per_worker: int | None = None,
    progress: Progress | None = None,
    **step_options: Any,
) -> DistributedTracks:
    """:func:`qpik.track` of each mapping of ``targets`` (one clip, or one set of target
    trajectories, each), over a Ray cluster: the tracks in chunks of ``chunk_size``, each
    worker running its chunk's tracks on ``threads_per_worker`` threads.

    Every track starts from ``config`` as it is at the call, with its own copies of the
    configuration, tasks and limits, so each is the local ``qpik.track(copy.deepcopy(config),
    ...)`` of that mapping, and ``config`` is not moved. The arguments ``address``,
    ``chunk_size``, ``threads_per_worker`` and ``progress`` are those of :func:`solve_many`
    (counted in tracks); the others :func:`qpik.track`'s. A chunk that fails is reported in
    :attr:`DistributedTracks.failures`; the other chunks' trajectories are kept.

    The step's options are checked here first as :func:`qpik.track` checks them; each clip's
    rows and ``steps_per_frame`` are checked by its worker (a bad one fails its chunk, the
    message naming what was wrong).

    Raises:
        MissingDependency: if Ray is not installed.
        InvalidParameter: if a mapping holds a task not in ``tasks``, or for a bad option.
        TypeError: for an option :func:`qpik.track` does not take.
    """
    clips = [indexed_targets(tasks, mapping)[0] for mapping in targets]
    options = {"dt": dt, "steps_per_frame": steps_per_frame, **step_options}
    check_track_options(options)
    ray = import_ray()
    threads = worker_threads(threads_per_worker)
    chunks = chunk_bounds(len(clips), chunk_size, threads, ray, address)
    problem = ray.put((config, tuple(tasks), tuple(limits), options))
    remote = ray.remote(track_chunk).options(num_cpus=threads)
    refs = [remote.remote(problem, clips[start:stop], threads) for start, stop in chunks]
    outcomes, failures = gather(ray, refs, chunks, progress, len(clips))
    kept = sorted(outcomes)
    trajectories = tuple(trajectory for number in kept for trajectory in outcomes[number])
    return DistributedTracks(trajectories, chunk_indices(chunks, kept), failures)


class Failed(NamedTuple):
    """What a worker returns for a chunk whose work raised: ``"Type: message"``."""

    error: str


Problem = tuple[Configuration, tuple[Task, ...], tuple[Limit, ...], dict[str, Any]]


def solve_chunk(
    problem: Problem,
    targets: dict[int, np.ndarray],
    starts: np.ndarray,
    seeds: np.ndarray,
    threads: int,
) -> BatchSolution | Failed:
    """A worker's chunk of :func:`solve_many`: the local batch on ``threads`` threads."""
    config, tasks, limits, options = problem
    try:
        return local_solve_many(
            config,
            tasks,
            {tasks[i]: array for i, array in targets.items()},
            limits,
            starts=starts,
            seeds=seeds,
            threads=threads,
            **options,
        )
    except Exception as error:  # reported with its chunk, whatever it is
        return Failed(f"{type(error).__name__}: {error}")


def track_chunk(
    problem: Problem, clips: list[dict[int, np.ndarray]], threads: int
) -> list[Trajectory] | Failed:
    """A worker's chunk of :func:`track_many`: each clip tracked from its own copy of the
    problem, ``threads`` clips at a time."""

    def one(clip: dict[int, np.ndarray]) -> Trajectory:
        config, tasks, limits, options = copy.deepcopy(problem)
        return track(
            config, tasks, {tasks[i]: array for i, array in clip.items()}, limits, **options
        )

    try:
        with ThreadPoolExecutor(threads) as pool:
            return list(pool.map(one, clips))
    except Exception as error:  # reported with its chunk, whatever it is
        return Failed(f"{type(error).__name__}: {error}")


def check_track_options(options: dict[str, Any]) -> None:
    """``options`` of :func:`qpik.track` checked as it checks them: no unknown name
    (``TypeError``), and the step's (:func:`qpik.step.step_options`)."""
    parameters = inspect.signature(track).parameters
    arguments = inspect.signature(track).bind(None, (), {}, **options).arguments
    value = {name: arguments.get(name, parameters[name].default) for name in parameters}
    step_options(value["dt"], value["damping"], value["method"], value["solver"], value["gamma"])


def import_ray() -> Any:
    """The ``ray`` module.

    Raises:
        MissingDependency: if Ray is not installed, naming the extra.
    """
    try:
        import ray
    except ImportError as missing:
        raise MissingDependency(f"qpik.distributed needs Ray: {RAY_EXTRA}") from missing
    return ray


def connect(ray: Any, address: str | None) -> None:
    """Connect to the cluster at ``address`` unless this process already is (see
    :func:`solve_many`); None starts a local one."""
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False if address is None else None)


def worker_threads(threads_per_worker: int | None) -> int:
    """``threads_per_worker`` checked: an int >= 1, 1 for None."""
    if threads_per_worker is None:
        return 1
    if count(threads_per_worker, "threads_per_worker") < 1:
        raise InvalidParameter(f"threads_per_worker must be >= 1, got {threads_per_worker}")
    return int(threads_per_worker)


def chunk_bounds(
    size: int, chunk_size: int | None, threads: int, ray: Any, address: str | None
) -> list[tuple[int, int]]:
    """``(start, stop)`` of each chunk of ``size`` items, connected to the cluster first: by
    ``chunk_size``, or :data:`CHUNKS_PER_SLOT` chunks for each slot of ``threads`` CPUs."""
    if chunk_size is not None and count(chunk_size, "chunk_size") < 1:
        raise InvalidParameter(f"chunk_size must be >= 1, got {chunk_size}")
    connect(ray, address)
    if chunk_size is None:
        slots = max(1, int(ray.cluster_resources().get("CPU", 1)) // threads)
        chunk_size = max(1, math.ceil(size / (CHUNKS_PER_SLOT * slots)))
    return [(start, min(start + chunk_size, size)) for start in range(0, size, chunk_size)]


def gather(
    ray: Any,
    refs: list[Any],
    chunks: list[tuple[int, int]],
    progress: Progress | None,
    size: int,
) -> tuple[dict[int, Any], tuple[ChunkFailure, ...]]:
    """Each chunk's outcome as it finishes, by number, and the chunks that failed."""
    numbers = {ref: number for number, ref in enumerate(refs)}
    outcomes: dict[int, Any] = {}
    failures: dict[int, ChunkFailure] = {}
    pending, done = list(refs), 0
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        number = numbers[ready[0]]
        start, stop = chunks[number]
        try:
            outcome = ray.get(ready[0])
        except ray.exceptions.RayError as error:  # a worker or node lost, a result unreadable
            outcome = Failed(f"{type(error).__name__}: {error}")
        if isinstance(outcome, Failed):
            failures[number] = ChunkFailure(number, np.arange(start, stop), outcome.error)
        else:
            outcomes[number] = outcome
        done += stop - start
        if progress is not None:
            progress(done, size)
    return outcomes, tuple(failures[number] for number in sorted(failures))


def chunk_indices(chunks: list[tuple[int, int]], kept: list[int]) -> np.ndarray:
    """The input indices of the items of the chunks ``kept``, in order."""
    return np.concatenate(
        [np.arange(*chunks[number]) for number in kept] or [np.zeros(0, dtype=int)]
    )


def indexed_targets(
    tasks: Sequence[Task], targets: Mapping[Task, npt.ArrayLike]
) -> tuple[dict[int, np.ndarray], int]:
    """``targets`` keyed by each task's position in ``tasks`` (the tasks travel once, their
    targets by chunk), and the number of items.

    Raises:
        InvalidParameter: if a key is not one of ``tasks`` or the arrays differ in length.
    """
    if not isinstance(targets, Mapping):
        raise InvalidParameter(f"targets must map tasks to arrays, got {type(targets).__name__}")
    positions = {id(task): i for i, task in enumerate(tasks)}
    arrays: dict[int, np.ndarray] = {}
    for task, value in targets.items():
        if id(task) not in positions:
            raise InvalidParameter(f"targets holds {task!r}, which is not one of the tasks")
        arrays[positions[id(task)]] = np.asarray(value)
    lengths = {len(array) if array.ndim else -1 for array in arrays.values()}
    if len(lengths) != 1 or -1 in lengths:
        shapes = [array.shape for array in arrays.values()]
        raise InvalidParameter(
            f"targets must hold one array (N, ...) per task, all of one length N, got {shapes}"
        )
    return arrays, lengths.pop()


def check_failures(failures: tuple[ChunkFailure, ...]) -> None:
    """Raise :class:`ChunkFailed` naming each of ``failures``, if any."""
    if failures:
        lines = [
            f"chunk {failure.chunk} (items {failure.indices[0]} to {failure.indices[-1]}): "
            f"{failure.error}"
            for failure in failures
        ]
        raise ChunkFailed(f"{len(failures)} chunk(s) failed: " + "; ".join(lines))
