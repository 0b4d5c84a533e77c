"""The files ``qpik run`` and ``qpik compare`` write beside their summary: a plot and videos.

Everything that could stop them being written (the file name's ending, its folder, a missing
package, no OpenGL backend) is checked before the run, so a long run is not lost at the end.
"""

from __future__ import annotations

import os
from pathlib import Path

from .._util.output import check_output
from ..solve import SolveResult
from .compare import Comparison
from .scenario import Scenario

PathLike = str | os.PathLike[str]


def check_artifacts(
    scenario: Scenario, plot: PathLike | None = None, video: PathLike | None = None
) -> None:
    """Check that the plot (PNG) and the video (GIF or MP4) of a run of ``scenario`` can be
    written.

    Raises:
        InvalidOutput: for a wrong ending, or a folder that is missing or read-only.
        MissingDependency: naming the extra to install (``qpik[plot]``, ``qpik[render]``).
        RenderingUnavailable: if offscreen rendering does not work here.
    """
    if plot is not None:
        from .plot import check_plotting

        check_output(plot, (".png",), "plot")
        check_plotting()
    if video is not None:
        from ..render import check_rendering, check_video_path

        check_video_path(video)
        check_rendering(scenario.model)


def write_run_artifacts(
    scenario: Scenario,
    result: SolveResult,
    plot: PathLike | None = None,
    video: PathLike | None = None,
) -> None:
    """Write the plot (:func:`qpik.plot.plot_run`) and the video of one run."""
    if plot is not None:
        from .plot import plot_run

        plot_run(scenario, result, plot)
    if video is not None:
        from ..render import save_run_video

        save_run_video(scenario.model, result.trajectory, scenario.tasks, video)


def comparison_video_paths(comparison: Comparison, video: PathLike) -> list[Path]:
    """Where ``compare --render OUT.gif`` writes each row's video: ``OUT_ROW.gif``, with the
    row's label made file-safe ("qp+adaptive" → ``OUT_qp-adaptive.gif``)."""
    path = Path(video)
    return [
        path.with_name(f"{path.stem}_{row.method.replace('+', '-')}{path.suffix}")
        for row in comparison.rows
    ]


def write_comparison_videos(comparison: Comparison, video: PathLike) -> list[Path]:
    """Render each row's run to its own video (see :func:`comparison_video_paths`)."""
    from ..render import save_run_video

    scenario = comparison.scenario
    paths = comparison_video_paths(comparison, video)
    for path, run in zip(paths, comparison.runs, strict=True):
        save_run_video(scenario.model, run.trajectory, scenario.tasks, path)
    return paths
