"""One PNG of a comparison: task error, step norm, and each joint against its range."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..exceptions import QpikError
from ..limits.joint_position import JointPositionLimit
from .compare import Comparison


def plot_comparison(comparison: Comparison, path: str | Path) -> None:
    """Write a PNG: error and step norm per iteration (log scale), joints within their ranges.

    Raises:
        QpikError: if matplotlib is not installed (``pip install "qpik[plot]"``).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as missing:
        raise QpikError('plotting needs matplotlib: pip install "qpik[plot]"') from missing
    model = comparison.scenario.model
    limit = JointPositionLimit(model)
    joints = limit.joints
    columns = 4
    joint_rows = -(-len(joints) // columns)
    figure = plt.figure(figsize=(13, 3.2 * (1 + joint_rows)), layout="constrained")
    grid = figure.add_gridspec(1 + joint_rows, columns)
    error_axes = figure.add_subplot(grid[0, :2])
    step_axes = figure.add_subplot(grid[0, 2:])
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for index, (row, run) in enumerate(zip(comparison.rows, comparison.runs, strict=True)):
        color = colors[index % len(colors)]
        error = np.maximum(run.error_history.max(axis=1), 1e-16)
        error_axes.semilogy(error, color=color, label=row.method)
        if run.iterations:
            norms = np.maximum(np.linalg.norm(run.displacements, axis=1), 1e-16)
            step_axes.semilogy(np.arange(1, run.iterations + 1), norms, color=color)
    error_axes.axhline(comparison.scenario.tol, color="gray", linestyle=":", label="tolerance")
    error_axes.set(xlabel="iteration", ylabel="task error [m or rad]", title="Task error")
    error_axes.legend()
    step_axes.set(xlabel="iteration", ylabel="|dq| [rad]", title="Step norm")
    for axes in (error_axes, step_axes):
        axes.set_xscale("symlog", linthresh=10)
    for number, joint in enumerate(joints):
        axes = figure.add_subplot(grid[1 + number // columns, number % columns])
        low, high = model.jnt_range[joint]
        axes.axhspan(low, high, color="green", alpha=0.08)
        axes.axhline(low, color="green", linewidth=0.8)
        axes.axhline(high, color="green", linewidth=0.8)
        address = model.jnt_qposadr[joint]
        for index, run in enumerate(comparison.runs):
            axes.plot(run.trajectory[:, address], color=colors[index % len(colors)])
        axes.set(title=f"{model.joint(joint).name} (range shaded)", xlabel="iteration")
        axes.set_xscale("symlog", linthresh=10)
        axes.set_ylabel("[rad]")
    figure.suptitle(f"{comparison.scenario.path.name}: {comparison.scenario.description}"[:140])
    figure.savefig(path, dpi=90)
    plt.close(figure)
