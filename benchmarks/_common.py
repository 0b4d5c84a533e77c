"""What the benchmarks share: the machine line, a median-of-repeats timer, and the file each
full run writes into the docs."""

from __future__ import annotations

import argparse
import contextlib
import datetime
import io
import os
import platform
import shlex
import statistics
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "docs" / "_generated"
"""Where a full run writes what it printed, as ``SCRIPT.md``; the guides in docs/ include it."""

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


def interleaved(
    loops: Mapping[str, Callable[[int], None]], repeats: int, calls: int
) -> dict[str, list[float]]:
    """Each loop's :func:`per_call_us` over ``repeats`` rounds, the loops taking turns within a
    round so that the machine's load falls on all alike; each warmed up first (``calls // 2``)."""
    for run in loops.values():
        run(calls // 2)
    times: dict[str, list[float]] = {name: [] for name in loops}
    for _ in range(repeats):
        for name, run in loops.items():
            times[name].append(per_call_us(run, calls))
    return times


def median(values: list[float]) -> float:
    return statistics.median(values)


def progress(label: str, done: int, total: int) -> None:
    """Report progress on stderr every tenth of ``total``, so long runs show they are alive."""
    step = max(total // 10, 1)
    if done % step == 0 or done == total:
        print(f"  {label}: {done}/{total}", file=sys.stderr, flush=True)


def add_out_option(parser: argparse.ArgumentParser) -> None:
    """``--out DIR``: where :func:`written` puts the printed table."""
    parser.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="also write what is printed to DIR/SCRIPT.md (default: docs/_generated for a full "
        "run, which the docs include; nowhere for --quick or a part of the run)",
    )


@contextlib.contextmanager
def written(script: str, out: Path | None, full: bool) -> Iterator[Callable[..., None]]:
    """A ``print`` for the run's table: it prints and, once the run has finished, the text it
    printed goes to ``OUT/SCRIPT.md``, its first line headed by the command. ``out`` defaults to
    :data:`GENERATED` for a ``full`` run (the one the docs quote) and to nowhere otherwise, so a
    quick or partial run never replaces the docs' table. What libraries print themselves
    (osqp's "Polishing not needed") reaches the terminal only."""
    name = Path(script).stem
    folder = out if out is not None else GENERATED if full else None
    printed = io.StringIO()

    def say(*values: object, flush: bool = False) -> None:
        print(*values, flush=flush)
        print(*values, file=printed)

    yield say
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{name}.md").write_text(f"`{command(name)}`: {printed.getvalue()}")


def command(name: str) -> str:
    """The command line of this run of benchmark ``name``, less its ``--out``."""
    given = sys.argv[1:]
    out = [i for i, argument in enumerate(given) if argument == "--out"]
    dropped = {*out, *(i + 1 for i in out)}
    kept = [a for i, a in enumerate(given) if i not in dropped and not a.startswith("--out=")]
    return shlex.join(["python", f"benchmarks/{name}.py", *kept])
