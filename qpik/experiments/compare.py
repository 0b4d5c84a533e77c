"""Run one scenario through several methods and measure each run the same way."""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..configuration import Configuration
from ..exceptions import InvalidParameter
from ..limits.diff_drive import DiffDriveBase
from ..limits.joint_position import JointPositionLimit
from ..mobile.baselines import polar_controller
from ..qp.damping import AdaptiveDamping, smallest_singular_value
from ..qp.methods import METHODS
from ..qp.problem import goal_jacobian
from ..solve import Progress, SolveResult, goal_errors
from ..tasks.base_heading import BaseHeadingTask
from .scenario import Scenario, load_scenario

ADAPTIVE = "+adaptive"
"""Suffix of a row label that runs its method with :class:`AdaptiveDamping`, e.g. "qp+adaptive"."""

DEFAULT_ROWS = ("qp", "dls", "pinv", "transpose")


class RunSummary(NamedTuple):
    """How one run went, measured against the scenario's limits whether the method saw them or not.

    Each limit declares its own measures (:meth:`Limit.violation`); the model's joint ranges are
    always measured (``range viol``), with or without a :class:`JointPositionLimit`.

    Attributes:
        method: Row label: a method, or a method with "+adaptive".
        converged: Whether every goal task met the tolerance.
        iterations: Steps taken.
        position_error: Final largest position error [m].
        orientation_error: Final largest orientation error [rad].
        max_step_norm: Largest ``|dq|`` of a step [rad or m].
        min_singular_value: Smallest singular value of the goal tasks' weighted Jacobian on
            the way (posture and other tasks without a goal left out).
        measures: Each limit measure's worst value over the run, by its label (e.g.
            ``"range viol [rad]"``, ``"speed/lim"``, ``"slip [m]"``), in the limits' order; and
            the two :data:`TOP_LEVEL` measures for a scenario with several priority levels.
        binding_limits: Bounds and rows that held back some step, as "limit: what", e.g.
            "JointPositionLimit: joint6 lower".
        mean_step_time: Mean wall time of one step [s].
        median_step_time: Median wall time of one step [s].
    """

    method: str
    converged: bool
    iterations: int
    position_error: float
    orientation_error: float
    max_step_norm: float
    min_singular_value: float
    measures: dict[str, float]
    binding_limits: tuple[str, ...]
    mean_step_time: float
    median_step_time: float


def summarize(scenario: Scenario, result: SolveResult, method: str | None = None) -> RunSummary:
    """Measure a run of ``scenario`` from its recorded trajectory and steps."""
    dt = scenario.dt
    measured = [JointPositionLimit(scenario.model), *scenario.limits]
    final = (result.trajectory[-1], np.zeros(scenario.model.nv))
    steps = [*zip(result.trajectory[:-1], result.displacements, strict=True), final]
    measures: dict[str, float] = {}
    for limit in measured:
        for q, dq in steps:
            for label, value in limit.violation(q, dq, dt).items():
                measures[label] = max(measures.get(label, value), value)
    top = _top_level_errors(scenario, result.trajectory)
    if top is not None:
        measures.update(zip(TOP_LEVEL, (top[-1], max(top)), strict=True))
    binding = sorted({str(a) for s in result.steps for a in s.active})
    config = scenario.configuration()
    times = result.step_times
    return RunSummary(
        method=method or scenario.method,
        converged=result.converged,
        iterations=result.iterations,
        position_error=float(result.error_history[-1, 0]),
        orientation_error=float(result.error_history[-1, 1]),
        max_step_norm=float(np.linalg.norm(result.displacements, axis=1).max(initial=0.0)),
        min_singular_value=min(
            (_goal_singular_value(scenario, config, q) for q in result.trajectory[:-1]),
            default=np.nan,
        ),
        measures=measures,
        binding_limits=tuple(binding),
        mean_step_time=float(np.mean(times)) if len(times) else 0.0,
        median_step_time=float(np.median(times)) if len(times) else 0.0,
    )


def _top_level_errors(scenario: Scenario, trajectory: np.ndarray) -> list[float] | None:
    """The top level's largest position error at each configuration of ``trajectory``, or None
    for a scenario with one level."""
    levels = sorted({task.priority for task in scenario.tasks})
    if len(levels) < 2:
        return None
    config = scenario.configuration()
    top = [task for task in scenario.tasks if task.priority == levels[0]]
    largest = []
    for q in trajectory:
        config.update(q)
        errors = [task.goal_error(config) for task in top]
        largest.append(max((error[0] for error in errors if error is not None), default=0.0))
    return largest


def _goal_singular_value(scenario: Scenario, config: Configuration, q: np.ndarray) -> float:
    config.update(q)
    residuals = [task.residual(config) for task in scenario.tasks]
    return smallest_singular_value(goal_jacobian(config, scenario.tasks, residuals))


class Comparison(NamedTuple):
    """The same scenario run through several methods.

    Attributes:
        scenario: The scenario.
        rows: One :class:`RunSummary` per method, in the order asked for.
        runs: The :class:`SolveResult` of each row, in the same order.
    """

    scenario: Scenario
    rows: tuple[RunSummary, ...]
    runs: tuple[SolveResult, ...]

    def as_dicts(self) -> list[dict[str, object]]:
        """The rows as plain dictionaries (JSON- and CSV-ready), a key per limit measure."""
        rows = []
        for row in self.rows:
            fields = row._asdict()
            measures = fields.pop("measures")
            rows.append(fields | measures | {"binding_limits": "; ".join(row.binding_limits)})
        return rows

    def to_json(self) -> str:
        """The rows as a JSON array (NaN written as null)."""
        rows = [
            {k: None if isinstance(v, float) and np.isnan(v) else v for k, v in row.items()}
            for row in self.as_dicts()
        ]
        return json.dumps(rows, indent=2)

    def to_csv(self, path: str | Path | None = None) -> str:
        """The rows as CSV text, also written to ``path`` if given."""
        rows = self.as_dicts()
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]) if rows else [])
        writer.writeheader()
        writer.writerows(rows)
        if path is not None:
            Path(path).write_text(buffer.getvalue())
        return buffer.getvalue()

    def table(self) -> str:
        """A fixed-width text table, a row per method, a column per limit measure."""
        labels = list(dict.fromkeys(label for row in self.rows for label in row.measures))
        header = (
            f"{'method':<13} {'conv':>4} {'iters':>5} {'pos err':>9} {'ori err':>9} "
            f"{'max |dq|':>9} {'min sigma':>9} {'step':>7}"
        )
        units = f"{'':<13} {'':>4} {'':>5} {'[m]':>9} {'[rad]':>9} {'[rad]':>9} {'':>9} {'[us]':>7}"
        for label in labels:
            name, _, unit = label.partition(" [")
            width = max(9, len(name))
            header += f" {name:>{width}}"
            units += f" {'[' + unit if unit else '':>{width}}"
        lines = [header, units]
        for row in self.rows:
            line = (
                f"{row.method:<13} {'yes' if row.converged else 'no':>4} {row.iterations:>5} "
                f"{row.position_error:>9.2e} {row.orientation_error:>9.2e} "
                f"{row.max_step_norm:>9.3g} {row.min_singular_value:>9.3g} "
                f"{row.median_step_time * 1e6:>7.0f}"
            )
            for label in labels:
                width = max(9, len(label.partition(" [")[0]))
                value = row.measures.get(label)
                line += f" {'-' if value is None else format(value, '.3g'):>{width}}"
            lines.append(line)
        binding = [f"{row.method}: {', '.join(row.binding_limits)}" for row in self.rows]
        lines += [f"binding limits  {b}" for b in binding if not b.endswith(": ")]
        return "\n".join(lines)


BASE_ROWS = ("holonomic", "polar")
"""Rows for mobile bases: the QP without its :class:`DiffDriveBase` limit, and the polar
controller of :func:`qpik.baselines.polar_controller` driving the base alone."""

PRIORITY_ROWS = ("strict", "weighted")
"""Rows for task priorities: the QP with the scenario's levels (as "qp"), and the QP with every
task at one level, weighted by its costs alone."""

TOP_LEVEL = ("top end [m]", "top max [m]")
"""The measures of a scenario with several priority levels: the largest position error of the
top level's goal tasks at the end of the run, and over the run, start included."""


def parse_rows(labels: Sequence[str]) -> list[tuple[str, bool]]:
    """Check row labels ("qp", "dls+adaptive", "polar", ...): each as (method or base row,
    adaptive)."""
    rows = []
    for label in labels:
        method = label.removesuffix(ADAPTIVE)
        adaptive = label.endswith(ADAPTIVE)
        if label not in (*BASE_ROWS, *PRIORITY_ROWS) and (
            method not in METHODS or (adaptive and method not in ("qp", "dls"))
        ):
            valid = [*METHODS, "qp" + ADAPTIVE, "dls" + ADAPTIVE, *BASE_ROWS, *PRIORITY_ROWS]
            raise InvalidParameter(f"unknown method {label!r}; valid: {', '.join(valid)}")
        rows.append((method, adaptive))
    return rows


def check_rows(scenario: Scenario, labels: Sequence[str]) -> None:
    """Check that ``scenario`` can run every row: "holonomic" needs a :class:`DiffDriveBase`
    limit, "polar" a base heading task with a goal and ``[polar]`` gains.

    Raises:
        InvalidParameter: naming the row and what it needs.
    """
    parse_rows(labels)
    if "holonomic" in labels and not any(isinstance(lim, DiffDriveBase) for lim in scenario.limits):
        raise InvalidParameter("the holonomic row needs a diff_drive limit to leave out")
    heading = next((t for t in scenario.tasks if isinstance(t, BaseHeadingTask)), None)
    if "polar" in labels and (heading is None or heading.goal is None or scenario.polar is None):
        raise InvalidParameter(
            "the polar row needs a base_heading task with a goal and the scenario's [polar] "
            "gains k_rho, k_alpha, k_beta"
        )


def compare(
    scenario: Scenario | str | Path,
    methods: Sequence[str] = DEFAULT_ROWS,
    adaptive: AdaptiveDamping | None = None,
    progress: Callable[[str], Progress] | None = None,
) -> Comparison:
    """Run ``scenario`` from its start through each method and summarize every run.

    Args:
        scenario: A :class:`Scenario` or the path of a scenario file.
        methods: Row labels: "qp", "dls", "pinv", "transpose"; "qp+adaptive" or
            "dls+adaptive" for those methods with :class:`AdaptiveDamping`; and for a
            scenario with a differential-drive base, "holonomic" (the QP without its
            :class:`DiffDriveBase` limit) and "polar" (the polar controller with the scenario's
            ``[polar]`` gains, driving the base alone to its heading task's goal); "strict" (the
            QP with the tasks' priority levels) and "weighted" (every task at one level).
        adaptive: The adaptive damping law of the "+adaptive" rows (default: its defaults).
        progress: Called with each row's label before its run; returns that run's progress
            callback (as for :func:`qpik.solve`). None reports nothing.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    check_rows(scenario, methods)
    law = adaptive or AdaptiveDamping()
    rows, runs = [], []
    for label, (method, is_adaptive) in zip(methods, parse_rows(methods), strict=True):
        report = None if progress is None else progress(label)
        if label == "holonomic":
            holonomic = [lim for lim in scenario.limits if not isinstance(lim, DiffDriveBase)]
            run = scenario.run("qp", limits=holonomic, progress=report)
        elif label == "polar":
            run = polar_run(scenario, report)
        elif label == "weighted":
            weighted = [task.at_priority(0) for task in scenario.tasks]
            run = scenario.run("qp", tasks=weighted, progress=report)
        elif label == "strict":
            run = scenario.run("qp", progress=report)
        else:
            damping = law if is_adaptive else None
            run = scenario.run(method, damping, progress=report)  # type: ignore[arg-type]
        rows.append(summarize(scenario, run, label))
        runs.append(run)
    return Comparison(scenario, tuple(rows), tuple(runs))


def polar_run(scenario: Scenario, progress: Progress | None = None) -> SolveResult:
    """Drive the scenario's base with the polar controller, from the start to the goal of its
    :class:`BaseHeadingTask`, other joints held; ``progress`` as for :func:`qpik.solve`.

    Each step moves ``v dt`` along the heading, then turns by ``ω dt``: the discretization the
    QP's no-slip row describes, so both are measured alike.

    Raises:
        InvalidParameter: if the scenario has no base heading task or no ``[polar]`` gains.
    """
    check_rows(scenario, ["polar"])
    heading = next(t for t in scenario.tasks if isinstance(t, BaseHeadingTask))
    assert heading.goal is not None and scenario.polar is not None  # check_rows saw to it
    config = scenario.configuration()
    goals = scenario.tasks
    tolerance = scenario.tol
    history, trajectory = [goal_errors(config, goals)], [config.q]
    displacements: list[np.ndarray] = []
    times: list[float] = []
    dq = np.zeros(scenario.model.nv)
    while max(history[-1]) > tolerance and len(times) < scenario.steps:
        start = time.perf_counter()
        pose = config.data.qpos[heading.qpos]
        command = polar_controller(pose, heading.goal, *scenario.polar)
        forward, turn = command.forward * scenario.dt, command.yaw_rate * scenario.dt
        dq[heading.dofs] = [forward * math.cos(pose[2]), forward * math.sin(pose[2]), turn]
        times.append(time.perf_counter() - start)
        config.integrate(dq)
        displacements.append(dq.copy())
        history.append(goal_errors(config, goals))
        trajectory.append(config.q)
        if progress is not None:
            progress(len(times), history[-1])
    return SolveResult(
        q=config.q,
        converged=max(history[-1]) <= tolerance,
        iterations=len(times),
        error_history=np.array(history),
        trajectory=np.array(trajectory),
        displacements=np.array(displacements).reshape(-1, scenario.model.nv),
        steps=(),
        step_times=np.array(times),
        total_iterations=len(times),
    )
