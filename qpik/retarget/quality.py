"""The record of a retargeted motion's quality, and the thresholds its figures use."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

CONTACT_HEIGHT = 0.1
"""A source foot below this height [m] above the floor may be in contact."""
CONTACT_SPEED = 0.4
"""... and moving horizontally slower than this [m/s]."""
SKATING_SPEED = 0.3
"""A robot sole faster than this [m/s] during source contact is skating (the issue's goal: at
most 2 % of contact frames)."""
FLOOR_TOLERANCE = 0.01
"""A geom deeper than this [m] below the floor counts as a floor frame (the goal: none)."""
SELF_TOLERANCE = 0.005
"""An arm deeper than this [m] into the torso or legs counts as a self-penetration frame."""


@dataclass(frozen=True)
class Metrics:
    """The quality of a retargeted motion (see :func:`qpik.retarget.metrics`).

    Attributes:
        frames: The number of frames.
        keypoint_errors: Robot body → (mean, max) distance [m] to its target (the last stage's
            entries with a position weight, on the scaled motion with its offsets).
        position_error_mean: Mean of those distances over every body and frame [m].
        position_error_max: Their largest [m].
        floor_penetration: The deepest any robot geom goes below the floor [m] (0 if none).
        floor_frames: The fraction of frames with a geom deeper than :data:`FLOOR_TOLERANCE`.
        foot_skating: The fastest a robot sole moves horizontally during source contact [m/s].
        skating_frames: The fraction of source-contact foot-frames whose robot sole is faster
            than :data:`SKATING_SPEED` (0 without contact).
        range_excess: The farthest a hinge or slide goes outside its range [rad or m].
        speed_excess: The most a degree of freedom's speed passes its limit [rad/s or m/s]
            (the model's ``max_velocity`` numerics of its joints, a free root left out; None
            where it has none).
        self_penetration: The deepest an arm goes into the torso or legs [m].
        self_frames: The fraction of frames deeper than :data:`SELF_TOLERANCE`.
        frames_per_second: The retargeter's speed, where it measured it.
    """

    frames: int
    keypoint_errors: dict[str, tuple[float, float]]
    position_error_mean: float
    position_error_max: float
    floor_penetration: float
    floor_frames: float
    foot_skating: float
    skating_frames: float
    range_excess: float
    speed_excess: float | None
    self_penetration: float
    self_frames: float
    frames_per_second: float | None = field(default=None)

    UNITS: ClassVar[dict[str, str]] = {
        "frames": "",
        "position_error_mean": "m",
        "position_error_max": "m",
        "floor_penetration": "m",
        "floor_frames": "fraction",
        "foot_skating": "m/s",
        "skating_frames": "fraction",
        "range_excess": "rad",
        "speed_excess": "rad/s",
        "self_penetration": "m",
        "self_frames": "fraction",
        "frames_per_second": "1/s",
    }
    """The columns of :meth:`as_dict` and their units."""

    def as_dict(self) -> dict[str, Any]:
        """One row for a table or CSV: :attr:`UNITS`' columns (the per-body errors left out)."""
        return {name: getattr(self, name) for name in self.UNITS}

    def rows(self) -> list[tuple[str, Any, str]]:
        """``(name, value, unit)`` per column, then ``error NAME`` (mean and max) per body."""
        table = [(name, getattr(self, name), unit) for name, unit in self.UNITS.items()]
        for body, (mean, worst) in self.keypoint_errors.items():
            table.append((f"error {body}", (mean, worst), "m (mean, max)"))
        return table
