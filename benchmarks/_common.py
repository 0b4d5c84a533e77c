"""What the benchmarks share: the machine line and a median-of-repeats timer."""

from __future__ import annotations

import datetime
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# The soak and the fuzz live in tests/ (which ships in the sdist; benchmarks/ does not), and their
# benchmarks run the same code at full length: importing this module puts tests/ on the path.
sys.path.insert(1, str(ROOT / "tests"))


def machine() -> str:
    """One line naming the machine, Python and date, printed above every benchmark table."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next(line.split(":", 1)[1].strip() for line in info if "model name" in line)
    except (OSError, StopIteration):
        pass
    today = datetime.date.today().isoformat()
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {today}"


def per_call_us(run: Callable[[int], None], calls: int) -> float:
    """Wall time of ``run(calls)`` divided by ``calls``, in microseconds."""
    start = time.perf_counter()
    run(calls)
    return (time.perf_counter() - start) / calls * 1e6


def median(values: list[float]) -> float:
    return statistics.median(values)


def progress(label: str, done: int, total: int) -> None:
    """Report progress on stderr every tenth of ``total``, so long runs show they are alive."""
    step = max(total // 10, 1)
    if done % step == 0 or done == total:
        print(f"  {label}: {done}/{total}", file=sys.stderr, flush=True)
