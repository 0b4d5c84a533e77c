"""Import time: ``python -X importtime -c "import qpik"``, the median over runs of qpik's
cumulative figure, and the same less mujoco's own (which qpik cannot make faster), so that a
busy machine shows what qpik adds.

    python benchmarks/import_time.py              # 5 runs
    python benchmarks/import_time.py --runs 9 --path /tmp/other_tree   # another tree's qpik
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys


def cumulative(stderr: str, module: str) -> float:
    """The cumulative import time [s] of the top-level ``module`` in an importtime report."""
    for line in stderr.splitlines():
        fields = line.split("|")
        if len(fields) == 3 and fields[2].strip() == module:
            return int(fields[1]) * 1e-6
    raise ValueError(f"{module} not in the importtime report")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--path", help="a directory holding the qpik to time (PYTHONPATH)")
    args = parser.parse_args()
    env = dict(os.environ)
    if args.path:
        env["PYTHONPATH"] = args.path
    totals, without = [], []
    for _ in range(args.runs):
        report = subprocess.run(
            [sys.executable, "-X", "importtime", "-c", "import qpik"],
            capture_output=True,
            text=True,
            check=True,
            env=env,
        ).stderr
        qpik, mujoco = cumulative(report, "qpik"), cumulative(report, "mujoco")
        totals.append(qpik)
        without.append(qpik - mujoco)
    print(
        f"import qpik: median {statistics.median(totals):.3f} s "
        f"({', '.join(f'{t:.3f}' for t in totals)}); less mujoco's "
        f"{statistics.median(without):.3f} s ({', '.join(f'{t:.3f}' for t in without)})"
    )


if __name__ == "__main__":
    main()
