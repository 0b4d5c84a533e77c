"""Reliability: random valid and broken inputs through the public API, outcomes counted.

The trials and what they check are :func:`stress.fuzz` (tests/stress.py and tests/trials.py),
which the tests run short.

    python benchmarks/reliability.py              # 20,000 trials
    python benchmarks/reliability.py --quick      # 1,000 trials
"""

from __future__ import annotations

import argparse

from _common import add_out_option, machine, progress, written
from stress import ROBOTS, SOLVERS, fuzz

from qpik.qp.methods import METHODS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1,000 trials")
    add_out_option(parser)
    args = parser.parse_args()
    trials = 1_000 if args.quick else 20_000
    report = fuzz(trials, progress=lambda done: progress("trials", done, trials))
    with written(__file__, args.out, full=not args.quick) as say:
        say(
            f"{report.trials} trials on {', '.join(ROBOTS)} (and diffdrive_arm and a zero-DOF "
            f"model in the extra classes), methods {', '.join(METHODS)}, "
            f"backends {', '.join(SOLVERS)}; {machine()}"
        )
        say()
        say("| outcome | trials |")
        say("|---|---:|")
        for outcome, count in report.outcomes.most_common():
            say(f"| {outcome} | {count} |")
        say(
            f"| limit violated or wrong step accepted (silent wrong answer) | {report.violations} |"
        )
        say(f"| non-finite value returned | {report.non_finite} |")
        say()
        say(
            "Trials per class, or argument broken in the 'arguments' class: "
            + ", ".join(f"{k} {v}" for k, v in sorted(report.broken.items()))
        )


if __name__ == "__main__":
    main()
