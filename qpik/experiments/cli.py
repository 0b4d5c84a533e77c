"""The ``qpik`` command: ``qpik run``, ``qpik compare``, ``qpik view``, ``qpik reach``,
``qpik retarget`` and ``qpik list``.

Exit codes: 0 the run converged (for ``compare``: the row of the scenario's own method, or the
first row when that method is not among them; for ``reach``: the map was written; for
``retarget``: every clip was retargeted); 1 it ran but did not converge, or a step failed (for
``reach``: a chunk of solves failed on Ray; for ``retarget``: a clip failed, each named on
stderr while the others finish); 2 bad input (a scenario, a robot or frame, an option, an output
path, a missing package or display), reported before anything runs. ``view`` exits 0 when its
window closes.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .._util.output import check_output
from ..exceptions import QpikError, QpikWarning
from ..qp.methods import METHODS
from ..robots import ROBOTS_DIR, bundled_robots
from ..solve import Progress
from . import retargeting
from .artifacts import check_artifacts, write_comparison_videos, write_run_artifacts
from .bundled import SCENARIOS_DIR, bundled_scenarios
from .compare import DEFAULT_ROWS, Comparison, RunSummary, check_rows, compare, summarize
from .progress import ProgressBar, wanted
from .reach import ReachMap, plan_map, solve_map
from .scenario import Scenario, load_scenario
from .viewer import check_display, view

CONVERGED, NOT_CONVERGED, BAD_INPUT = 0, 1, 2
"""The exit codes of the command."""

SCENARIO_HELP = "a scenario file (TOML), or the name of a bundled one (see qpik list)"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code: :data:`CONVERGED`, :data:`NOT_CONVERGED` or
    :data:`BAD_INPUT`. A reader that closes the pipe early (``qpik list | head``) ends the output
    quietly."""
    try:
        return command(argv)
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error at exit
        return CONVERGED


def command(argv: Sequence[str] | None) -> int:
    """Parse ``argv`` and run the command it names."""
    args = parser().parse_args(argv)
    if args.command == "list":
        print(listing())
        return CONVERGED
    if args.command == "reach":
        return reach_command(args)
    if args.command == "retarget":
        with printed_warnings():
            bar = ProgressBar(len(args.clips)) if wanted(args.progress) else None
            return retargeting.run(args, bar)
    with printed_warnings():
        try:
            scenario = load_scenario(args.scenario)
            labels = args.methods.split(",") if args.command == "compare" else []
            check_before_running(scenario, labels, args)
        except QpikError as error:
            print(f"qpik: error: {error}", file=sys.stderr)
            return BAD_INPUT
        bar = ProgressBar(scenario.steps) if wanted(getattr(args, "progress", False)) else None
        try:
            if args.command == "view":
                view(scenario)
                return CONVERGED
            if args.command == "run":
                return run_command(scenario, args, bar)
            return compare_command(scenario, labels, args, bar)
        except OSError as error:  # an output that became unwritable during the run
            print(
                f"qpik: error: cannot write {error.filename or 'the output'}: {error.strerror}",
                file=sys.stderr,
            )
            return BAD_INPUT
        except QpikError as error:
            if bar is not None:
                bar.finish()
            print(f"qpik: {args.command} failed: {error}", file=sys.stderr)
            return NOT_CONVERGED


def parser() -> argparse.ArgumentParser:
    """The command line: ``run``, ``compare``, ``view``, ``list``, ``reach``, ``retarget``
    and ``--version``."""
    parser = argparse.ArgumentParser(prog="qpik", description="Differential IK on MuJoCo.")
    parser.add_argument("--version", action="version", version=f"qpik {package_version()}")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a scenario and print a summary")
    run.add_argument("scenario", help=SCENARIO_HELP)
    run.add_argument("--method", choices=METHODS, help="override the scenario's method")
    versus = commands.add_parser("compare", help="run a scenario through several methods")
    versus.add_argument("scenario", help=SCENARIO_HELP)
    versus.add_argument(
        "--methods",
        default=",".join(DEFAULT_ROWS),
        help="comma-separated rows: qp, dls, pinv, transpose, qp+adaptive, dls+adaptive; "
        "nullspace; holonomic, polar for a differential-drive base; strict, weighted for task "
        "priorities",
    )
    versus.add_argument("--plot", type=Path, help="write a PNG of the runs (needs qpik[plot])")
    versus.add_argument("--csv", type=Path, help="write the table as CSV")
    video = "write a video of the run, .gif or .mp4 (needs qpik[render]; MUJOCO_GL=egl headless)"
    run.add_argument(
        "--plot", type=Path, metavar="FILE.png", help="write a PNG of the run (needs qpik[plot])"
    )
    run.add_argument("--render", type=Path, metavar="OUT.gif|OUT.mp4", help=video)
    versus.add_argument(
        "--render", type=Path, metavar="OUT.gif|OUT.mp4", help=video + "; one per row, OUT_ROW.gif"
    )
    for command in (run, versus):
        command.add_argument(
            "--progress",
            action=argparse.BooleanOptionalAction,
            help="draw a progress bar on stderr (default: only when stderr is a terminal)",
        )
    live = commands.add_parser(
        "view", help="run a scenario live in MuJoCo's viewer; drag its target"
    )
    live.add_argument("scenario", help=SCENARIO_HELP)
    commands.add_parser("list", help="list the bundled robots and scenarios")
    add_reach(commands)
    retargeting.add_parser(commands)
    return parser


def add_reach(commands: Any) -> None:
    """The ``qpik reach`` subcommand's options."""
    reach = commands.add_parser(
        "reach", help="map where a robot's frame reaches, and in how many orientations"
    )
    reach.add_argument("robot", help="a bundled robot (see qpik list) or an MJCF/URDF file")
    reach.add_argument("--frame", required=True, help="the frame to map: a site, body or geom")
    reach.add_argument("--grid", type=float, default=0.05, help="voxel edge [m] (default 0.05)")
    reach.add_argument(
        "--orientations",
        type=int,
        default=50,
        help="orientations tried per voxel, 0 for positions alone (default 50)",
    )
    reach.add_argument("--seed", type=int, default=0, help="seed of the sampling and restarts")
    reach.add_argument("--threads", type=int, help="threads of the local batch")
    reach.add_argument(
        "--ray", action="store_true", help="solve over a Ray cluster (needs qpik[ray])"
    )
    reach.add_argument(
        "--address", help="with --ray: the cluster, auto or ray://HOST:10001 (default: local)"
    )
    reach.add_argument("--out", type=Path, required=True, metavar="MAP.npz", help="the map")
    reach.add_argument(
        "--plot", type=Path, metavar="MAP.png", help="write slices of the map (needs qpik[plot])"
    )
    reach.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        help="draw a progress bar on stderr (default: only when stderr is a terminal)",
    )


def reach_command(args: argparse.Namespace) -> int:
    """``qpik reach``: the map written to ``--out`` (and ``--plot``), its summary on stdout."""
    with printed_warnings():
        try:
            check_output(args.out, (".npz",), "map")
            if args.plot is not None:
                from .plot import check_plotting

                check_output(args.plot, (".png",), "plot")
                check_plotting()
            if args.ray:
                from ..distributed import import_ray

                import_ray()
            plan = plan_map(
                args.robot,
                args.frame,
                grid=args.grid,
                orientations=args.orientations,
                seed=args.seed,
            )
        except QpikError as error:
            print(f"qpik: error: {error}", file=sys.stderr)
            return BAD_INPUT
        bar = None
        if wanted(args.progress):
            bar = ProgressBar(len(plan.targets), unit="solve").start(f"reach {args.robot}")
        try:
            reach_map = solve_map(
                plan,
                threads=args.threads,
                ray=args.ray,
                address=args.address,
                progress=None if bar is None else lambda done, _total: bar(done),
            )
        except QpikError as error:
            print(f"qpik: reach failed: {error}", file=sys.stderr)
            return NOT_CONVERGED
        finally:
            if bar is not None:
                bar.finish()
        reach_map.save(args.out)
        if args.plot is not None:
            reach_map.plot(args.plot)
        print(reach_report(reach_map, args.out))
        return CONVERGED


def check_before_running(scenario: Scenario, labels: list[str], args: argparse.Namespace) -> None:
    """Everything that could stop a command after its run, checked before it: the rows, the
    output paths, the packages and the display they need.

    Raises:
        QpikError: the first problem found.
    """
    check_rows(scenario, labels)
    if args.command == "view":
        check_display()
        return
    if args.command == "compare" and args.csv is not None:
        check_output(args.csv, (".csv",), "table")
    check_artifacts(scenario, args.plot, args.render)


def package_version() -> str:
    """The installed distribution's version, or the package's own when run from a source tree."""
    try:
        return version("qpik")
    except PackageNotFoundError:
        from .. import __version__

        return __version__


def run_command(scenario: Scenario, args: argparse.Namespace, bar: ProgressBar | None) -> int:
    """``qpik run``: one run, its summary on stdout."""
    method = args.method or scenario.method
    result = scenario.run(args.method, progress=None if bar is None else bar.start(method))
    if bar is not None:
        bar.finish()
    summary = summarize(scenario, result, method)
    print(report(scenario, summary))
    write_run_artifacts(scenario, result, args.plot, args.render)
    return CONVERGED if summary.converged else NOT_CONVERGED


def compare_command(
    scenario: Scenario, labels: list[str], args: argparse.Namespace, bar: ProgressBar | None
) -> int:
    """``qpik compare``: the table on stdout, and the CSV, the plot and the videos if asked
    for."""
    comparison = compare(scenario, labels, progress=None if bar is None else rows(bar, labels))
    if bar is not None:
        bar.finish()
    if scenario.description:
        print(scenario.description)
    print(comparison.table())
    if args.csv:
        comparison.to_csv(args.csv)
    if args.plot:
        from .plot import plot_comparison

        plot_comparison(comparison, args.plot)
    if args.render:
        write_comparison_videos(comparison, args.render)
    return CONVERGED if own_row(comparison).converged else NOT_CONVERGED


def rows(bar: ProgressBar, labels: list[str]) -> Callable[[str], Progress]:
    """The bar restarted for each row of ``labels``, labelled "row (k/n)"."""
    numbers = iter(range(1, len(labels) + 1))
    return lambda label: bar.start(f"{label} ({next(numbers)}/{len(labels)})")


def own_row(comparison: Comparison) -> RunSummary:
    """The row the exit code of ``qpik compare`` follows: the scenario's own method's, or the
    first row when that method is not among the rows."""
    method = comparison.scenario.method
    return next((row for row in comparison.rows if row.method == method), comparison.rows[0])


@contextmanager
def printed_warnings(stream: TextIO | None = None) -> Iterator[None]:
    """Print qpik's warnings as one line each, ``qpik: warning: ...``, on ``stream`` (stderr
    by default), as they come; other warnings as Python prints them."""
    stream = sys.stderr if stream is None else stream
    with warnings.catch_warnings():
        warnings.simplefilter("default", QpikWarning)
        python_show = warnings.showwarning

        def show(message: Warning | str, category: type[Warning], *rest: Any, **kw: Any) -> None:
            if issubclass(category, QpikWarning):
                print(f"qpik: warning: {message}", file=stream)
            else:
                python_show(message, category, *rest, **kw)

        warnings.showwarning = show
        yield


def listing() -> str:
    """What ``qpik list`` prints: the bundled robots and scenarios, with their descriptions."""
    lines = [f"robots ({ROBOTS_DIR}), for qpik.load_robot(NAME) or robot = NAME in a scenario:"]
    lines += [f"  {name}" for name in bundled_robots()]
    scenarios = bundled_scenarios()
    width = max(map(len, scenarios), default=0)
    lines += ["", f"scenarios ({SCENARIOS_DIR}), for qpik run NAME or qpik compare NAME:"]
    lines += [f"  {name:<{width}}  {text}".rstrip() for name, text in scenarios.items()]
    return "\n".join(lines)


def reach_report(reach_map: ReachMap, out: Path) -> str:
    """What ``qpik reach`` prints."""
    within = int(reach_map.within.sum())
    reached = int((reach_map.index > 0).sum())
    orientations = len(reach_map.orientations)
    rate = reach_map.solves / max(reach_map.seconds, 1e-9)
    x, y, z = (len(axis) for axis in (reach_map.x, reach_map.y, reach_map.z))
    return "\n".join(
        [
            f"robot:        {reach_map.robot} ({reach_map.kind} {reach_map.frame!r}, base "
            f"{np.round(reach_map.base, 3).tolist()} m, reach {reach_map.reach:.3f} m)",
            f"grid:         {reach_map.grid:g} m, {x} x {y} x {z} voxels, {within} within reach",
            f"orientations: {orientations or 'none (positions alone)'} per voxel",
            f"solves:       {reach_map.solves} in {reach_map.seconds:.1f} s ({rate:.0f} solves/s)",
            f"reached:      {reached} voxels ({100 * reached / max(within, 1):.1f} % of those "
            f"within reach), mean index {reach_map.index[reach_map.within].mean():.3f}",
            f"map:          {out}",
        ]
    )


def report(scenario: Scenario, summary: RunSummary) -> str:
    """The summary ``qpik run`` prints."""
    method = summary.method
    solver = f", solver {scenario.solver}" if method == "qp" else " (limits ignored)"
    lines = [
        f"scenario:        {scenario.path} (robot {scenario.robot}, method {method}{solver})",
        f"converged:       {'yes' if summary.converged else 'no'} "
        f"(tolerance {scenario.tol:g}, at most {scenario.steps} steps)",
        f"iterations:      {summary.iterations}",
        f"position error:  {summary.position_error:.3e} m",
        f"orientation err: {summary.orientation_error:.3e} rad",
        *(f"{label + ':':<16} {value:.3e}" for label, value in summary.measures.items()),
        f"step time:       {summary.mean_step_time * 1e6:.0f} us mean, "
        f"{summary.median_step_time * 1e6:.0f} us median",
    ]
    if scenario.description:
        lines.insert(0, scenario.description)
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
