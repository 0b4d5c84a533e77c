"""The compiled path: steps and solves of the built-in tasks and limits in qpik's C++ core.

:func:`compiled_step` and :func:`compiled_solve` run a step or a solve in ``qpik._core`` when
every task and limit is exactly a class with a kernel (:data:`qpik.kernels.KERNELS`, not a
subclass), the method is "qp" and the solver "daqp"; otherwise they return None and the caller
takes the Python reference path, which gives the same numbers (tests hold the two equal to
1e-12; with strict priority levels, whose null-space bases come from another SVD, to 1e-8, as
:mod:`qpik.qp.hierarchy` says why; where both condition an ill-scaled QP, to 1e-9).

A *plan* (the kernels and buffers of one configuration with one list of tasks and limits) is
built on the first step and reused while the same objects come back: each kernel is made from
its object's ``kernel_parameters``, a task's target is copied in when ``kernel_target`` gives
another array, and a changed ``kernel_settings`` rebuilds the plan. Nothing here knows one
task or limit from another.

If the core cannot be used (it failed to import, or was built against another MuJoCo), the
steps take the Python path and :data:`AVAILABLE` is False with :data:`REASON` saying why; a
first such step warns once, and :func:`require` raises :class:`CompiledCoreUnavailable`.
"""

from __future__ import annotations

import copy
import operator
import warnings
import weakref
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import mujoco
import numpy as np

from . import kernels
from ._native import AVAILABLE as AVAILABLE
from ._native import REASON as REASON
from ._native import core as _core
from ._native import unusable as unusable
from ._util.compatibility import check_same_model
from ._util.validate import LARGEST, SMALLEST_DT, positive
from .configuration import Configuration, limited_joints
from .exceptions import CompiledCoreUnavailable, ConcurrentUse, NoSolutionFound, QpikError
from .kernels import KERNELS, NO_TARGET
from .limits.joint_velocity import JointVelocityLimit
from .limits.limit import Bounds, Equality, Inequality, Limit
from .qp.damping import AdaptiveDamping, resolve_damping
from .qp.methods import METHODS
from .qp.problem import Problem, priority_levels
from .qp.types import Solution, StepOptions, StepRecord
from .tasks.task import Task

_warned = False
_UNSET = object()  # no target copied into the core yet


def require() -> None:
    """Raise :class:`CompiledCoreUnavailable` (with the reason) unless the core can be used."""
    if not AVAILABLE:
        raise CompiledCoreUnavailable(str(REASON))


def eligible(
    tasks: Sequence[Task], limits: Sequence[Limit], method: str = "qp", solver: str = "daqp"
) -> bool:
    """Whether the compiled path takes these tasks and limits: classes with a kernel exactly
    (:data:`qpik.kernels.KERNELS`, no subclasses), at any priorities, the "qp" method and the
    "daqp" solver."""
    return (
        method == "qp"
        and solver == "daqp"
        and len(tasks) > 0
        and all(type(task) in KERNELS and isinstance(task, Task) for task in tasks)
        and all(type(limit) in KERNELS and isinstance(limit, Limit) for limit in limits)
    )


class CompiledStep:
    """One compiled step: its displacement, the tasks' errors, and its QP on demand.

    Everything is read from one record that the step filled and no later step touches.

    Attributes:
        dq: The displacement ``(nv,)``.
        dt: The timestep [s].
        task_errors: Each task's unweighted error, in the order given.
    """

    __slots__ = ("_plan", "_problem", "dq", "dt", "record", "task_errors")

    def __init__(self, plan: _Plan, record: np.ndarray, dt: float) -> None:
        self._plan = plan
        self.record = record
        self.dt = dt
        self.dq = record[: plan.nv]
        self.task_errors = tuple([record[a:b] for a, b in plan.error_slices])
        self._problem: Problem | None = None

    def __reduce__(self) -> tuple[type[StepRecord], tuple[Problem, Solution]]:
        """Pickled and copied by value, without the plan (which holds the core's pointers)."""
        return StepRecord, (self.problem, self.solution)

    @property
    def damping(self) -> float:
        """The λ used."""
        return float(self.record[self._plan.layout.damping])

    @property
    def problem(self) -> Problem:
        """The step's :class:`Problem`, built from the record on first access."""
        if self._problem is None:
            self._problem = self._plan.problem(self.record)
        return self._problem

    @property
    def solution(self) -> Solution:
        """DAQP's answer as a :class:`Solution`, with the rows' and the bounds' multipliers."""
        nv, multipliers = self._plan.nv, self.multipliers
        split = nv + self._plan.layout.equalities
        problem = self.problem
        return Solution(
            self.dq,
            "optimal",
            None if problem.equality is None else multipliers[nv:split],
            None if problem.inequality is None else multipliers[split:],
            multipliers[:nv],
        )

    @property
    def multipliers(self) -> np.ndarray:
        r"""DAQP's multipliers :math:`\mu` ``(nv + equality rows + inequality rows,)``: the
        bounds', then the equality and inequality rows', with
        :math:`H \Delta q + c + \mu_{bounds} + M_{eq}^\top \mu_{eq} + M_{in}^\top \mu_{in} = 0`:
        > 0 at an upper bound or a binding row, < 0 at a lower bound, 0 where nothing binds (a
        fixed DOF's is the one that balances the gradient there)."""
        layout = self._plan.layout
        start = layout.multipliers
        constraints = layout.equalities + int(self.record[layout.in_count])
        return self.record[start : start + self._plan.nv + constraints]

    @property
    def exitflag(self) -> int:
        """DAQP's exit flag (>= 1: solved)."""
        return int(self.record[self._plan.layout.exitflag])


class _Plan:
    """The core's plan for one configuration and one tuple of tasks and limits: each one's
    kernel (:mod:`qpik.kernels`), made from its ``kernel_parameters``."""

    def __init__(
        self, config: Configuration, tasks: Sequence[Task], limits: Sequence[Limit]
    ) -> None:
        model = config.model
        check_same_model(model, tasks, limits)  # raises: the Python path then says so
        self.tasks, self.limits = tuple(tasks), tuple(limits)
        # The core holds pointers to these three: the previous displacement is written in place.
        self.model, self.data, self.previous = model, config.data, config._previous
        core = self.core = _core.Plan(model._address, config.data._address, config._previous)
        # Read before the kernels are made, the counter first, as sync() reads them: a change in
        # another thread meanwhile is then seen by the next sync().
        self.changes = kernels.changes
        items: tuple[Task | Limit, ...] = (*tasks, *limits)
        self.settings = [(item, item.kernel_settings()) for item in items if item.kernel_settings()]
        self.tuning = [task.kernel_tuning() for task in tasks]  # as the kernels hold them
        for task in tasks:
            core.add_task(KERNELS[type(task)].name, task.kernel_parameters(model))
        self.equality_sources: tuple[tuple[str, str], ...] = ()
        self.inequality_labels: tuple[tuple[str, str], ...] = ()  # each limit's, in order
        self.bounded: list[tuple[int, np.ndarray]] = []  # (limit index, dofs) of bounds
        for index, limit in enumerate(limits):
            core.add_limit(KERNELS[type(limit)].name, limit.kernel_parameters(model))
            self._add_labels(index, limit)
        # What sync() copies: the tasks that take a target.
        self.targets = [(i, t) for i, t in enumerate(tasks) if t.kernel_target() is not NO_TARGET]
        self.seen: list[object] = [_UNSET] * len(tasks)
        for index, (cost, gain, lm_damping, _) in enumerate(self.tuning):
            if lm_damping:
                core.tune(index, cost, gain, lm_damping)
        self._views: tuple[Any, ...] | None = None
        priorities = [task.priority for task in tasks]
        ranks = {priority: rank for rank, priority in enumerate(sorted(set(priorities)))}
        if len(ranks) > 1:
            core.set_levels(np.array([ranks[p] for p in priorities], dtype=np.intc))
        self.layout = layout = core.finish()
        self.levels = priority_levels(priorities, core.task_rows())
        self.exitflag = layout.exitflag
        self.nv = model.nv
        start, self.error_slices = layout.error, []
        for task in tasks:
            size = len(task.cost)
            self.error_slices.append((start, start + size))
            start += size

    def _add_labels(self, index: int, limit: Limit) -> None:
        """The limit's row labels and bounded DOFs, as the problem's sources name them."""
        labels = limit.kernel_labels()
        counts = (len(labels.equalities), len(labels.inequalities))
        if self.core.limit_labels(index) != counts:
            raise RuntimeError(
                f"{type(limit).__name__}.kernel_labels() gives {counts} equality and inequality "
                f"labels, its kernel {KERNELS[type(limit)].name!r} "
                f"{self.core.limit_labels(index)}: they must agree"
            )
        self.equality_sources += tuple((limit.name, row) for row in labels.equalities)
        self.inequality_labels += tuple((limit.name, row) for row in labels.inequalities)
        dofs = self.core.limit_dofs(index)
        if dofs:
            self.bounded.append((index, np.array(dofs, dtype=int)))

    def matches(self, tasks: Sequence[Task], limits: Sequence[Limit]) -> bool:
        """Whether ``tasks`` and ``limits`` are this plan's objects, in its order."""
        return (
            len(tasks) == len(self.tasks)
            and len(limits) == len(self.limits)
            and all(map(operator.is_, tasks, self.tasks))
            and all(map(operator.is_, limits, self.limits))
        )

    def sync(self) -> bool:
        """Copy replaced targets and tasks' new costs, gains and ``lm_damping`` into the core;
        False if the plan no longer fits (a setting or a priority changed, or the rows of
        nonzero cost) or a target is missing (the Python path then raises its error).

        The tasks' tunings and the items' settings are looked at only when one may have changed
        since (:data:`qpik.kernels.changes`), and each tuned task is told to its kernel alone: a
        loop that sets a cost every step pays for one task's copy."""
        changes = kernels.changes  # read first: a change writes it after itself
        if changes != self.changes:
            for item, settings in self.settings:
                if item.kernel_settings() != settings:
                    return False
            tuning, core = self.tuning, self.core
            for index, task in enumerate(self.tasks):
                tuned = task._tuning  # kernel_tuning() without a call
                if tuned is not tuning[index]:
                    cost, gain, lm_damping, priority = tuned
                    if priority != tuning[index][3] or not core.tune(index, cost, gain, lm_damping):
                        return False
                    tuning[index] = tuned
            self.changes = changes
        seen, core = self.seen, self.core
        for index, task in self.targets:
            target = task.kernel_target()
            if target is not seen[index]:
                if target is None:
                    return False
                core.set_target(index, target)
                seen[index] = target
        return True

    def problem(self, record: np.ndarray) -> Problem:
        """The :class:`Problem` stored in a step's record (views of it)."""
        if self._views is None:
            self._views = self._problem_views()
        (jacobian, rows), target, damping, lower, upper, boxes, equality = self._views
        bounds: list[Bounds | None] = [None] * len(self.limits)
        for index, dofs, low, high in boxes:
            bounds[index] = Bounds(dofs, record[low], record[high])
        eq = None
        if equality is not None:
            matrix, vector, shape = equality
            eq = (record[matrix].reshape(shape), record[vector])
        ineq, inequality_sources = self._inequality(record)
        return Problem(
            record[jacobian].reshape(rows, self.nv),
            record[target],
            float(record[damping]),
            record[lower],
            record[upper],
            tuple(bounds),
            None if eq is None else Equality(*eq),
            ineq,
            tuple(limit.name for limit in self.limits),
            self.equality_sources,
            inequality_sources,
            self.levels,
        )

    def _inequality(
        self, record: np.ndarray
    ) -> tuple[Inequality | None, tuple[tuple[str, str], ...]]:
        """The step's inequality rows (as many as its limits gave) and their sources."""
        layout, nv = self.layout, self.nv
        count = int(record[layout.in_count])
        if count == 0:
            return None, ()
        matrix, vector, labels = layout.in_matrix, layout.in_vector, layout.in_labels
        rows = Inequality(
            record[matrix : matrix + count * nv].reshape(count, nv),
            record[vector : vector + count],
        )
        found = record[labels : labels + count].astype(int)
        return rows, tuple(self.inequality_labels[i] for i in found)

    def _problem_views(self) -> tuple[Any, ...]:
        """Where each part of the Problem lies in a record."""
        layout, nv = self.layout, self.nv

        def span(start: int, size: int) -> slice:
            return slice(start, start + size)

        rows, neq = layout.rows, layout.equalities
        boxes, start = [], layout.own_bounds
        for index, dofs in self.bounded:
            n = len(dofs)
            boxes.append((index, dofs, slice(start, start + n), slice(start + n, start + 2 * n)))
            start += 2 * n
        return (
            (span(layout.jacobian, rows * nv), rows),
            span(layout.target, rows),
            layout.damping,
            span(layout.lower, nv),
            span(layout.upper, nv),
            boxes,
            (span(layout.eq_matrix, neq * nv), span(layout.eq_vector, neq), (neq, nv))
            if neq
            else None,
        )


_PLANS: weakref.WeakKeyDictionary[Configuration, _Plan] = weakref.WeakKeyDictionary()


def plan_for(config: Configuration, tasks: Sequence[Task], limits: Sequence[Limit]) -> _Plan | None:
    """The cached plan of ``config`` with ``tasks`` and ``limits`` (built if they changed), its
    targets current; None if the compiled path does not take them (:func:`eligible`, the core
    unavailable), or their own input is wrong (a :class:`QpikError` while building: a frame
    name the model lacks, another model's limit; or a target missing), which the Python path
    then raises.

    Raises:
        Exception: anything else that fails while building a plan (a kernel's parameters that
            its factory does not read as given): a glue bug, never a slower step in Python.
    """
    global _warned, _last
    last, plan = _last  # one read of one tuple: another thread may replace it, never half
    if last is None or last() is not config:
        plan = _PLANS.get(config)
    if plan is None or not plan.matches(tasks, limits):
        if not eligible(tasks, limits):
            return None
        if not AVAILABLE:
            if not _warned:
                warnings.warn(f"{REASON}; stepping in Python", RuntimeWarning, stacklevel=4)
                _warned = True
            return None
        plan = _build(config, tasks, limits)
        if plan is None:
            return None
        _PLANS[config] = plan
    if not plan.sync():  # a setting changed, or a target is missing
        plan = _build(config, tasks, limits)
        if plan is None or not plan.sync():
            _PLANS.pop(config, None)
            _last = (None, None)
            return None
        _PLANS[config] = plan
    if plan is not _last[1]:
        _last = (weakref.ref(config), plan)
    return plan


def _build(config: Configuration, tasks: Sequence[Task], limits: Sequence[Limit]) -> _Plan | None:
    """A new plan, or None where the user's input is wrong (the Python path raises it); a
    :class:`ConcurrentUse` is raised (stepping in Python instead would race just the same)."""
    try:
        return _Plan(config, tasks, limits)
    except ConcurrentUse:
        raise
    except QpikError:
        return None


_last: tuple[Any, Any] = (None, None)
"""A weak reference to the configuration stepped last, and its plan: the common loop's plan is
found without hashing the configuration. Replaced whole, never edited: threads stepping their
own configurations each read a matching pair."""


def compiled_step(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    dt: object,
    damping: object,
    method: str = "qp",
    solver: str = "daqp",
) -> CompiledStep | None:
    """One step in the core, or None if it cannot take this one (or DAQP's answer fails, or
    breaks a row): the caller then steps in Python, which also checks the arguments, retries
    the QP, and raises its errors. The core takes ``dt`` and
    ``damping`` only where those checks would pass: a float ``dt`` in
    ``[SMALLEST_DT, LARGEST]``, and a float ``damping`` in ``[0, LARGEST]``, "adaptive" or an
    :class:`AdaptiveDamping`.
    """
    if method != "qp" or solver != "daqp":
        return None
    if not isinstance(dt, float) or not SMALLEST_DT <= dt <= LARGEST:  # False for NaN
        return None
    damped = core_damping(damping)
    if damped is None:
        return None
    if (
        type(config) is not Configuration
        or type(tasks) not in (list, tuple)
        or type(limits) not in (list, tuple)
    ):
        return None
    plan = plan_for(config, tasks, limits)
    if plan is None:
        return None
    dt = float(dt)
    record = plan.core.step(dt, *damped)
    if record[plan.exitflag] < 1.0:
        return None  # Python retries the problem, and raises if it still fails
    return CompiledStep(plan, record, dt)


def core_damping(damping: object) -> tuple[float, np.ndarray | None] | None:
    """``damping`` as the core takes it, (λ, None) or (0, adaptive's parameters); None where
    the core does not take it (the Python path then checks it): a float in ``[0, LARGEST]``,
    "adaptive" or an :class:`AdaptiveDamping`."""
    if isinstance(damping, float):
        return (damping, None) if 0.0 <= damping <= LARGEST else None
    adaptive = _adaptive(damping)
    return None if adaptive is None else (0.0, adaptive)


_DEFAULT_ADAPTIVE = AdaptiveDamping()


def _adaptive(damping: object) -> np.ndarray | None:
    """(threshold, max_damping, min_damping) of an adaptive damping, else None."""
    if isinstance(damping, str) and damping == "adaptive":
        damping = _DEFAULT_ADAPTIVE
    if type(damping) is AdaptiveDamping:
        return np.array([damping.threshold, damping.max_damping, damping.min_damping])
    return None


class CompiledSolve:
    """What :func:`compiled_solve` found: the fields of :class:`qpik.SolveResult`, and the
    steps of the returned attempt as :class:`CompiledStep` s, built on access."""

    def __init__(self, plan: _Plan, found: dict[str, Any], q: np.ndarray, dt: float) -> None:
        self.q = q
        self.converged = bool(found["score"] <= 1.0)
        self.error_history: np.ndarray = found["error_history"]
        self.trajectory: np.ndarray = found["trajectory"]
        self.displacements: np.ndarray = found["displacements"]
        self.step_times: np.ndarray = found["step_times"]
        self.iterations = len(self.step_times)
        self.attempts: int = found["attempts"]
        self.total_iterations: int = found["total_iterations"]
        self.failed_attempts: int = found["failed_attempts"]
        self.steps = CompiledSteps(plan, found["records"], dt)


class CompiledSteps(Sequence[CompiledStep]):
    """The steps of a solve, each a :class:`CompiledStep` made when first asked for."""

    def __init__(self, plan: _Plan, records: np.ndarray, dt: float) -> None:
        self._plan, self._records, self._dt = plan, records, dt

    def __len__(self) -> int:
        return len(self._records)

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return tuple(CompiledStep(self._plan, r, self._dt) for r in self._records[index])
        return CompiledStep(self._plan, self._records[index], self._dt)

    def __iter__(self) -> Iterator[CompiledStep]:
        return (CompiledStep(self._plan, record, self._dt) for record in self._records)

    def as_results(self, make: Callable[[CompiledStep], Any]) -> LazySteps:
        """These steps as the caller's result objects, each made by ``make`` when asked for."""
        return LazySteps(self, make)


class LazySteps(Sequence[Any]):
    """A solve's steps as result objects (e.g. :class:`qpik.StepResult`), made on access."""

    def __init__(self, steps: CompiledSteps, make: Callable[[CompiledStep], Any]) -> None:
        self._steps, self._make = steps, make

    def __len__(self) -> int:
        return len(self._steps)

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return tuple(self._make(step) for step in self._steps[index])
        return self._make(self._steps[index])

    def __iter__(self) -> Iterator[Any]:
        return (self._make(step) for step in self._steps)

    def __eq__(self, other: object) -> bool:
        return tuple(self) == other if isinstance(other, tuple) else NotImplemented

    def __reduce__(self) -> tuple[type[tuple[Any, ...]], tuple[tuple[Any, ...]]]:
        """Pickled and copied as the tuple of its results, as the Python path's steps are."""
        return tuple, (tuple(self),)

    __hash__ = None  # type: ignore[assignment]


def compiled_solve(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    dt: float,
    damping: object,
    tolerance: tuple[float, float],
    max_iters: int,
    deadline: float,
    restarts: int,
    seed: int | None,
    method: str = "qp",
    solver: str = "daqp",
) -> CompiledSolve | None:
    """:func:`qpik.solve`'s loop in the core, or None if it cannot take it.

    ``tolerance``, ``max_iters`` and ``restarts`` are validated already, ``limits`` include the
    trust region, ``deadline`` is on :func:`time.perf_counter`'s clock (``inf`` for none).
    Restarts draw from ``np.random.default_rng(seed)`` exactly as
    :func:`qpik.step.random_configuration` does: the core makes its ``np.random.PCG64(seed)`` at
    the first restart and draws from it through numpy's C interface. ``config`` ends at the
    returned configuration.

    A step the core cannot solve, or whose answer breaks a row, is solved as the Python path
    solves it (:class:`_Retry`); one that has no solution there either ends its attempt as
    failed, and the next restart goes on, as in the Python loop.
    """
    if method != "qp" or solver != "daqp":
        return None
    try:  # step() checks these; a bad one takes the Python path, which raises as it always did
        dt = positive(dt, "dt")
        resolved = resolve_damping(damping)
    except QpikError:
        return None
    if dt < SMALLEST_DT or type(config) is not Configuration:
        return None
    plan = plan_for(config, tasks, limits)
    if plan is None:
        return None
    found = plan.core.solve(
        *_loop_settings(config.model, tolerance, restarts, dt, resolved, max_iters),
        deadline,
        seed,
        _Retry(plan, dt),
    )
    return CompiledSolve(plan, found, config.q, dt)


def compiled_solve_many(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    options: StepOptions,
    tolerance: tuple[float, float],
    budget: tuple[int, int, float],
    targets: Sequence[tuple[int, np.ndarray]],
    starts: np.ndarray,
    seeds: Sequence[int | None],
    threads: int,
) -> dict[str, np.ndarray] | None:
    """:func:`compiled_solve` for each row of ``starts``, on ``threads`` threads, or None if
    the core cannot take them: the checked inputs of :func:`qpik.solve_many`.

    ``budget`` is (max_iters, restarts, max_time [s] of each solve, ``inf`` for none);
    ``targets`` (index in ``tasks``, ``(N, k)`` kernel targets); ``starts`` normalised. Each
    thread steps a plan of its own on a copy of ``config``. Solve ``i`` draws from
    ``np.random.default_rng(seeds[i])``: the core makes its ``np.random.PCG64(seeds[i])`` at its
    first restart and draws from it through numpy's C interface. It retries as
    :func:`compiled_solve` does; the GIL is taken back for a retry and to make a generator
    alone. Returns q ``(N, nq)``, errors ``(N, 2)``, time, iterations and converged ``(N,)``.
    """
    if options.method != "qp" or options.solver != "daqp" or type(config) is not Configuration:
        return None
    if not eligible(tasks, limits) or not AVAILABLE:
        return None
    plans = []
    for _ in range(min(threads, len(starts))):
        plan = _build(copy.copy(config), tasks, limits)
        if plan is None or not plan.sync():
            return None
        plans.append(plan)
    max_iters, restarts, max_time = budget
    found: dict[str, np.ndarray] = _core.solve_many(
        [plan.core for plan in plans],
        [_Retry(plan, options.dt) for plan in plans],
        [(index, np.ascontiguousarray(values)) for index, values in targets],
        np.ascontiguousarray(starts),
        *_loop_settings(config.model, tolerance, restarts, options.dt, options.damping, max_iters),
        max_time,
        list(seeds),
    )
    return found


def _loop_settings(
    model: mujoco.MjModel,
    tolerance: tuple[float, float],
    restarts: int,
    dt: float,
    damping: float | AdaptiveDamping,
    max_iters: int,
) -> tuple[Any, ...]:
    """The arguments of the core's solve loop that ``Plan.solve`` and ``solve_many`` share, in
    their order: the tolerances, the restarts' joints and ranges (read now: ranges may be edited
    between solves) and count, dt, λ (0 for adaptive) and the adaptive law, max_iters."""
    restart = limited_joints(model)
    adaptive = type(damping) is AdaptiveDamping
    return (
        tolerance[0], tolerance[1], restart.qpos, restart.low, restart.high, restarts, dt,
        0.0 if adaptive else damping, _adaptive(damping), max_iters,
    )  # fmt: skip


class _Retry:
    """A step the core's DAQP did not solve, solved as the Python path solves its QP
    (:data:`qpik.qp.methods.METHODS` "qp": verified, conditioned and retried, by priority levels),
    its answer written into the step's record; False if it has no solution."""

    __slots__ = ("options", "plan")

    def __init__(self, plan: _Plan, dt: float) -> None:
        self.plan = plan
        self.options = StepOptions(dt, 0.0, "qp", "daqp", None)  # λ is the record's

    def __call__(self, record: np.ndarray) -> bool:
        plan, layout, nv = self.plan, self.plan.layout, self.plan.nv
        problem = plan.problem(record)
        try:
            solution = METHODS["qp"].solve(problem, self.options)
        except NoSolutionFound:
            return False
        equality, inequality = solution.equality_multipliers, solution.inequality_multipliers
        bounds = solution.bound_multipliers
        if bounds is None:
            bounds = problem.bound_multipliers(solution.dq, equality, inequality)
        record[layout.dq : layout.dq + nv] = solution.dq
        start = layout.multipliers
        for values in (bounds, equality, inequality):
            if values is not None:
                record[start : start + len(values)] = values
                start += len(values)
        record[layout.exitflag] = 1.0
        return True


_TRUST: weakref.WeakKeyDictionary[mujoco.MjModel, dict[float, JointVelocityLimit]]
_TRUST = weakref.WeakKeyDictionary()


def trust_region(model: mujoco.MjModel, max_velocity: float) -> JointVelocityLimit:
    """``JointVelocityLimit(model, max_velocity)``, the same object for the same arguments, so
    that :func:`qpik.solve`'s trust region does not rebuild the plan on every call."""
    try:
        cache = _TRUST.setdefault(model, {})
    except TypeError:
        return JointVelocityLimit(model, max_velocity)
    limit = cache.get(max_velocity)
    if limit is None:
        limit = cache[max_velocity] = JointVelocityLimit(model, max_velocity)
    return limit


def compiled_track(
    config: Configuration,
    tasks: Sequence[Task],
    limits: Sequence[Limit],
    options: StepOptions,
    targets: Sequence[tuple[int, np.ndarray]],
    frames: int,
    steps_per_frame: int,
    retry: Callable[[int], Sequence[bool]],
) -> dict[str, np.ndarray] | None:
    """:func:`qpik.track`'s frames in the core, or None if it cannot take them.

    ``options`` are checked already (:func:`qpik.step.step_options`), ``targets`` hold each
    mapped task's index and its kernel targets ``(frames, size)`` (what ``kernel_target()``
    gives after ``set_target`` of each row), and the tasks hold frame 0's targets. A step the
    core's DAQP does not solve is ``retry(frame)``'s: it steps and integrates ``config`` as
    :func:`qpik.step` would, and gives whether each limit bound. Returns ``q``, ``dq`` (each
    frame's last step), ``errors`` ``(frames, tasks)`` and ``bound`` ``(frames, limits)``.
    """
    if options.method != "qp" or options.solver != "daqp" or type(config) is not Configuration:
        return None
    damping, adaptive = options.damping, _adaptive(options.damping)
    if not isinstance(damping, float) and adaptive is None:
        return None
    plan = plan_for(config, tasks, limits)
    if plan is None:
        return None
    found: dict[str, np.ndarray] = plan.core.track(
        targets,
        frames,
        steps_per_frame,
        options.dt,
        damping if adaptive is None else 0.0,
        adaptive,
        retry,
    )
    return found
