"""A one-line progress bar on stderr for long runs of ``qpik run``, ``qpik compare`` and
``qpik reach``."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

REDRAW_INTERVAL = 0.25
"""Least time [s] between two redraws of the bar: at most four a second, whatever the step rate."""

FIRST_DRAW = 1.0
"""Time [s] after the bar is made before it first shows: shorter commands draw nothing."""

BAR_WIDTH = 24
"""Characters of the bar itself."""


class ProgressBar:
    """A bar that redraws one line (``\\r``) as a solve goes, for :func:`qpik.solve`'s
    ``progress`` callback.

    Call :meth:`start` before each run, the bar itself (``bar(iterations, errors)``) after each
    step, and :meth:`finish` once at the end, which wipes the line so that what is printed next
    starts clean.

    Args:
        total: Most steps of a run (its ``max_iters``), the bar's full length.
        stream: Where to draw; stderr by default.
        clock: Seconds from an arbitrary origin; :func:`time.monotonic` by default.
        unit: What the bar counts ("step"; "solve" for a batch).
    """

    def __init__(
        self,
        total: int,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
        *,
        unit: str = "step",
    ) -> None:
        self.total = max(total, 1)
        self.unit = unit
        self.stream = sys.stderr if stream is None else stream
        self.clock = clock
        self.label = ""
        self.redraws = 0
        self._first = clock() + FIRST_DRAW
        self._next = float("inf")
        self._width = 0

    def start(self, label: str) -> ProgressBar:
        """Begin a run called ``label`` (a method, a row); returns the bar, the callback. Past
        :data:`FIRST_DRAW`, the run's first step draws at once, with its label."""
        self.label = label
        self._next = self._first
        return self

    def __call__(self, iterations: int, errors: tuple[float, float] | None = None) -> None:
        """Redraw after a step, unless the bar was made less than :data:`FIRST_DRAW` or the
        last redraw less than :data:`REDRAW_INTERVAL` ago: ``iterations`` steps (or units)
        taken so far, ``errors`` the goal's position [m] and orientation [rad] errors, if any."""
        now = self.clock()
        if now < self._next:
            return
        self._next = now + REDRAW_INTERVAL
        filled = min(BAR_WIDTH, BAR_WIDTH * iterations // self.total)
        bar = "#" * filled + "." * (BAR_WIDTH - filled)
        error = "" if errors is None else f", error {errors[0]:.2e} m {errors[1]:.2e} rad"
        self._draw(f"{self.label} [{bar}] {self.unit} {iterations}/{self.total}{error}")

    def finish(self) -> None:
        """Wipe the line, if anything was drawn."""
        if self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0

    def _draw(self, line: str) -> None:
        self.stream.write("\r" + line.ljust(self._width))
        self.stream.flush()
        self._width = max(self._width, len(line))
        self.redraws += 1


def wanted(asked: bool | None, stream: TextIO | None = None) -> bool:
    """Whether to draw a bar: as ``asked`` (``--progress`` / ``--no-progress``), else only when
    ``stream`` (stderr by default) is a terminal, so that logs and tests stay clean."""
    if asked is not None:
        return asked
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())
