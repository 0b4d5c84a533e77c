"""The ``qpik`` command: ``qpik run SCENARIO.toml`` and ``qpik compare SCENARIO.toml``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ..exceptions import QpikError
from ..methods import METHODS
from .compare import DEFAULT_ROWS, RunSummary, check_rows, compare, summarize
from .scenario import Scenario, load_scenario


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (0 done, 1 failed while running, 2 bad input)."""
    parser = argparse.ArgumentParser(prog="qpik", description="Differential IK on MuJoCo.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a scenario file and print a summary")
    run.add_argument("scenario", help="path to a scenario file (TOML)")
    run.add_argument("--method", choices=METHODS, help="override the scenario's method")
    versus = commands.add_parser("compare", help="run a scenario through several methods")
    versus.add_argument("scenario", help="path to a scenario file (TOML)")
    versus.add_argument(
        "--methods",
        default=",".join(DEFAULT_ROWS),
        help="comma-separated rows: qp, dls, pinv, transpose, qp+adaptive, dls+adaptive; "
        "holonomic, polar for a differential-drive base",
    )
    versus.add_argument("--plot", type=Path, help="write a PNG of the runs (needs qpik[plot])")
    versus.add_argument("--csv", type=Path, help="write the table as CSV")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        labels = args.methods.split(",") if args.command == "compare" else []
        check_rows(scenario, labels)
    except QpikError as error:
        print(f"qpik: error: {error}", file=sys.stderr)
        return 2
    try:
        if args.command == "run":
            result = scenario.run(args.method)
            method = args.method or scenario.method
            print(report(scenario, summarize(scenario, result, method)))
            return 0
        comparison = compare(scenario, labels)
        if scenario.description:
            print(scenario.description)
        print(comparison.table())
        if args.csv:
            comparison.to_csv(args.csv)
        if args.plot:
            from .plot import plot_comparison

            plot_comparison(comparison, args.plot)
    except OSError as error:
        print(
            f"qpik: error: cannot write {error.filename or 'the output'}: {error.strerror}",
            file=sys.stderr,
        )
        return 2
    except QpikError as error:
        print(f"qpik: {args.command} failed: {error}", file=sys.stderr)
        return 1
    return 0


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
