"""Soak: many steps toward random moving targets on each bundled robot; limits, NaN, memory.

The loop and what it checks are :func:`stress.soak` (tests/stress.py), which the tests run short.

    python benchmarks/soak.py              # 100,000 steps per robot
    python benchmarks/soak.py --quick      # 5,000 steps per robot
"""

from __future__ import annotations

import argparse

from _common import add_out_option, machine, progress, written
from stress import DT, soak

import qpik


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5,000 steps per robot")
    add_out_option(parser)
    args = parser.parse_args()
    steps = 5_000 if args.quick else 100_000
    with written(__file__, args.out, full=not args.quick) as say:
        say(f"{steps} steps per robot, dt {DT} s, daqp; {machine()}")
        say()
        say(
            "| robot | steps | range violation [rad] | speed violation [rad] | non-finite "
            "| memory after warm-up → end [MB] | time [s] |"
        )
        say("|---|---:|---:|---:|---:|---:|---:|")
        for robot in qpik.bundled_robots():
            r = soak(robot, steps, progress=lambda done, robot=robot: progress(robot, done, steps))
            say(
                f"| {r.robot} | {r.steps} | {r.position_violation:.1e} "
                f"| {r.velocity_violation:.1e} | {r.non_finite} "
                f"| {r.rss_start_mb:.1f} → {r.rss_end_mb:.1f} | {r.seconds:.1f} |"
            )


if __name__ == "__main__":
    main()
