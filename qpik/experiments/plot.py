"""PNGs of runs: task error, step norm, each joint against its range, and a mobile base's path.

:func:`plot_comparison` draws every row of a comparison, :func:`plot_run` one run; both draw
the same panels.
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import MissingDependency, MissingLimits
from ..limits.diff_drive import DiffDriveBase
from ..limits.joint_position import JointPositionLimit
from ..solve import SolveResult
from ..tasks.base_heading import BaseHeadingTask
from .compare import Comparison
from .scenario import Scenario

PLOT_EXTRA = 'pip install "qpik[plot]"'


def plot_comparison(comparison: Comparison, path: str | os.PathLike[str]) -> None:
    """Write a PNG of each row's run: error and step norm per iteration (log scale), joints
    within their ranges, and for a differential-drive base its path, heading and wheel speeds.

    Raises:
        MissingDependency: if matplotlib is not installed (``pip install "qpik[plot]"``).
    """
    labels = [row.method for row in comparison.rows]
    _plot(comparison.scenario, labels, comparison.runs, path)


def plot_run(
    scenario: Scenario, result: SolveResult, path: str | os.PathLike[str], label: str | None = None
) -> None:
    """Write a PNG of one run of ``scenario``, with the panels of :func:`plot_comparison`.

    Args:
        scenario: The scenario that was run.
        result: Its run, e.g. ``scenario.run()``.
        path: The PNG to write.
        label: The run's name in the legend (default: the scenario's method).

    Raises:
        MissingDependency: if matplotlib is not installed (``pip install "qpik[plot]"``).
    """
    _plot(scenario, [label or scenario.method], [result], path)


def check_plotting() -> None:
    """Check that matplotlib is installed.

    Raises:
        MissingDependency: naming the extra to install.
    """
    _pyplot()


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as missing:
        raise MissingDependency(f"plotting needs matplotlib: {PLOT_EXTRA}") from missing
    return plt


def _plot(
    scenario: Scenario,
    labels: Sequence[str],
    runs: Sequence[SolveResult],
    path: str | os.PathLike[str],
) -> None:
    plt = _pyplot()
    model = scenario.model
    base = next((lim for lim in scenario.limits if isinstance(lim, DiffDriveBase)), None)
    joints = [j for j in JointPositionLimit(model).joints if base is None or j not in base.joints]
    columns = 4
    base_rows = 0 if base is None else 1
    joint_rows = -(-len(joints) // columns)
    rows = 1 + base_rows + joint_rows
    figure = plt.figure(figsize=(13, 3.2 * rows + 0.4), layout="constrained")
    grid = figure.add_gridspec(rows, columns)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    runs_colored = [
        (label, run, colors[i % len(colors)])
        for i, (label, run) in enumerate(zip(labels, runs, strict=True))
    ]
    _error_and_step(
        figure.add_subplot(grid[0, :2]), figure.add_subplot(grid[0, 2:]), runs_colored, scenario.tol
    )
    if base is not None:
        _base_panels(
            figure.add_subplot(grid[1, :2]),
            figure.add_subplot(grid[1, 2]),
            figure.add_subplot(grid[1, 3]),
            scenario,
            base,
            runs_colored,
        )
    for number, joint in enumerate(joints):
        row, column = divmod(number, columns)
        _joint_panel(
            figure.add_subplot(grid[1 + base_rows + row, column]), model, joint, runs_colored
        )
    title = (
        f"{scenario.path.name}: {scenario.description}"
        if scenario.description
        else scenario.path.name
    )
    figure.suptitle(textwrap.fill(title, width=130))
    figure.savefig(path, dpi=90)
    plt.close(figure)


Colored = Sequence[tuple[str, SolveResult, str]]
"""(label, run, color) per run."""


def _error_and_step(error_axes: Any, step_axes: Any, runs: Colored, tol: float) -> None:
    for label, run, color in runs:
        error = np.maximum(run.error_history.max(axis=1), 1e-16)
        error_axes.semilogy(error, color=color, label=label)
        if run.iterations:
            norms = np.maximum(np.linalg.norm(run.displacements, axis=1), 1e-16)
            step_axes.semilogy(np.arange(1, run.iterations + 1), norms, color=color)
    error_axes.axhline(tol, color="gray", linestyle=":", label="tolerance")
    error_axes.set(xlabel="iteration", ylabel="task error [m or rad]", title="Task error")
    error_axes.legend()
    step_axes.set(xlabel="iteration", ylabel="|dq| [rad or m]", title="Step norm")
    for axes in (error_axes, step_axes):
        axes.set_xscale("symlog", linthresh=10)
        axes.set_xlim(left=0)


def _joint_panel(axes: Any, model: Any, joint: int, runs: Colored) -> None:
    low, high = model.jnt_range[joint]
    axes.axhspan(low, high, color="green", alpha=0.08)
    axes.axhline(low, color="green", linewidth=0.8)
    axes.axhline(high, color="green", linewidth=0.8)
    address = model.jnt_qposadr[joint]
    for _, run, color in runs:
        axes.plot(run.trajectory[:, address], color=color)
    axes.set(title=f"{model.joint(joint).name} (range shaded)", xlabel="iteration", ylabel="[rad]")
    axes.set_xscale("symlog", linthresh=10)


def _base_panels(
    path_axes: Any,
    heading_axes: Any,
    wheel_axes: Any,
    scenario: Scenario,
    base: DiffDriveBase,
    runs: Colored,
) -> None:
    """The base's path in the plane with heading arrows, its heading, and its wheel speeds."""
    model = scenario.model
    x, y = (model.jnt_qposadr[joint] for joint in base.joints[:2])
    dt = scenario.dt
    for _, run, color in runs:
        trajectory = run.trajectory
        headings = np.array([base.heading(q) for q in trajectory])
        path_axes.plot(trajectory[:, x], trajectory[:, y], color=color)
        arrows = np.unique(np.linspace(0, len(trajectory) - 1, 12).astype(int))
        path_axes.quiver(
            trajectory[arrows, x],
            trajectory[arrows, y],
            np.cos(headings[arrows]),
            np.sin(headings[arrows]),
            color=color,
            angles="xy",
            width=0.004,
        )
        heading_axes.plot(headings, color=color)
        try:
            wheels = np.array(
                [
                    base.wheel_speeds(q, dq, dt)
                    for q, dq in zip(trajectory[:-1], run.displacements, strict=True)
                ]
            ).reshape(-1, 2)
        except MissingLimits:
            continue  # no wheel radius or track width to turn the base's motion into wheel speeds
        steps = np.arange(1, len(wheels) + 1)
        wheel_axes.plot(steps, wheels[:, 0], color=color)
        wheel_axes.plot(steps, wheels[:, 1], color=color, linestyle="--")
    heading = next((t for t in scenario.tasks if isinstance(t, BaseHeadingTask)), None)
    if heading is not None and heading.goal is not None:
        goal_x, goal_y, goal_theta = heading.goal
        path_axes.plot(goal_x, goal_y, marker="*", markersize=12, color="black", linestyle="none")
        path_axes.quiver(
            goal_x,
            goal_y,
            np.cos(goal_theta),
            np.sin(goal_theta),
            color="black",
            angles="xy",
            width=0.004,
        )
        heading_axes.axhline(goal_theta, color="gray", linestyle=":", label="goal")
        heading_axes.legend()
    if base.max_wheel_speed is not None:
        for sign in (-1, 1):
            wheel_axes.axhline(sign * base.max_wheel_speed, color="red", linewidth=0.8)
    path_axes.set(xlabel="x [m]", ylabel="y [m]", title="Base path (arrows: heading)")
    path_axes.set_aspect("equal", adjustable="datalim")
    heading_axes.set(xlabel="iteration", ylabel="heading [rad]", title="Base heading")
    wheel_axes.plot([], [], color="gray", label="left")
    wheel_axes.plot([], [], color="gray", linestyle="--", label="right")
    wheel_axes.legend()
    wheel_axes.set(xlabel="iteration", ylabel="[rad/s]", title="Wheel speeds")
