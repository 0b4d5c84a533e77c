"""A motion: named keypoints with world positions and orientations per frame."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .._util.output import check_output
from ..exceptions import InvalidMotion, InvalidParameter
from . import quaternion

UNIT_TOLERANCE = 1e-6
"""How far from 1 a quaternion's norm may be in a :class:`Motion` (the loaders normalise)."""


@dataclass(frozen=True)
class Motion:
    """Keypoints over time in a Z-up world, in metres.

    Attributes:
        names: The ``K`` keypoint (human body) names.
        positions: ``(T, K, 3)`` world positions in [m], z up.
        orientations: ``(T, K, 4)`` unit quaternions ``[w, x, y, z]``: each keypoint's frame in
            the world.
        fps: Frames per second [1/s].
        source: The file the motion came from, or a label.
        oriented: False where the source gave positions only (``orientations`` then hold the
            identity, and a mapping should give them no rotation weight).

    The arrays are read-only copies; a bad value raises :class:`qpik.InvalidMotion` naming the
    source.
    """

    names: tuple[str, ...]
    positions: np.ndarray
    orientations: np.ndarray
    fps: float
    source: str = "motion"
    oriented: bool = True

    def __post_init__(self) -> None:
        where = self.source
        names = tuple(self.names)
        if not names or not all(isinstance(name, str) and name for name in names):
            raise InvalidMotion(f"{where}: keypoint names must be non-empty strings, got {names!r}")
        if len(set(names)) != len(names):
            repeated = sorted({name for name in names if names.count(name) > 1})
            raise InvalidMotion(f"{where}: keypoint names repeat: {', '.join(repeated)}")
        positions = np.array(self.positions, dtype=float)
        orientations = np.array(self.orientations, dtype=float)
        k = len(names)
        if positions.ndim != 3 or positions.shape[1:] != (k, 3) or positions.shape[0] < 1:
            raise InvalidMotion(
                f"{where}: positions must have shape (T, {k}, 3) with T >= 1 for {k} keypoints, "
                f"got {positions.shape}"
            )
        if orientations.shape != (*positions.shape[:2], 4):
            raise InvalidMotion(
                f"{where}: orientations must have shape {(*positions.shape[:2], 4)} "
                f"(T, K, 4 as w, x, y, z), got {orientations.shape}"
            )
        _check_finite(positions, names, where, "position")
        _check_finite(orientations, names, where, "quaternion")
        norms = np.linalg.norm(orientations, axis=-1)
        bad = np.argwhere(np.abs(norms - 1.0) > UNIT_TOLERANCE)
        if bad.size:
            frame, key = bad[0]
            raise InvalidMotion(
                f"{where}: the quaternion of {names[key]!r} at frame {frame} has norm "
                f"{norms[frame, key]:.6g}, not 1 (within {UNIT_TOLERANCE})"
            )
        fps = float(self.fps)
        if not math.isfinite(fps) or fps <= 0:
            raise InvalidMotion(f"{where}: fps must be a positive number, got {self.fps!r}")
        positions.flags.writeable = False
        orientations.flags.writeable = False
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "orientations", orientations)
        object.__setattr__(self, "fps", fps)
        object.__setattr__(self, "source", str(self.source))

    @property
    def frames(self) -> int:
        """The number of frames ``T``."""
        return int(self.positions.shape[0])

    @property
    def duration(self) -> float:
        """``(T − 1) / fps`` in [s]: the time of the last frame."""
        return (self.frames - 1) / self.fps

    def __len__(self) -> int:
        return self.frames

    def index(self, name: str) -> int:
        """The column of keypoint ``name``; :class:`qpik.InvalidMotion` lists the names if not."""
        try:
            return self.names.index(name)
        except ValueError:
            raise InvalidMotion(
                f"{self.source}: no keypoint named {name!r}; its keypoints are: "
                + ", ".join(self.names)
            ) from None

    def resample(self, fps: float) -> Motion:
        """The motion at ``fps`` frames per second over the same duration: frames at
        ``t_j = j / fps`` for ``t_j ≤ duration``, positions interpolated linearly and
        orientations by slerp between the two source frames around ``t_j``."""
        rate = float(fps)
        if not math.isfinite(rate) or rate <= 0:
            raise InvalidParameter(f"fps must be a positive number, got {fps!r}")
        count = math.floor(self.duration * rate + 1e-9) + 1
        where = np.arange(count) * (self.fps / rate)  # in source frames
        lower = np.minimum(np.floor(where).astype(int), max(self.frames - 2, 0))
        upper = np.minimum(lower + 1, self.frames - 1)
        alpha = (where - lower)[:, None]
        positions = (1 - alpha[..., None]) * self.positions[lower]
        positions += alpha[..., None] * self.positions[upper]
        orientations = quaternion.slerp(self.orientations[lower], self.orientations[upper], alpha)
        return Motion(self.names, positions, orientations, rate, self.source, self.oriented)

    def slice(self, start: int | None = None, stop: int | None = None) -> Motion:
        """Frames ``start`` to ``stop − 1`` (Python's slice rules); an empty range raises
        :class:`qpik.InvalidParameter`."""
        chosen = range(self.frames)[slice(start, stop)]
        if not chosen:
            raise InvalidParameter(
                f"slice({start}, {stop}) of a {self.frames}-frame motion holds no frame"
            )
        part = slice(chosen.start, chosen.stop)
        return Motion(
            self.names,
            self.positions[part],
            self.orientations[part],
            self.fps,
            self.source,
            self.oriented,
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the keypoint ``.npz`` that :func:`load_motion` reads back (``names``,
        ``positions``, ``orientations``, ``fps``); returns the path."""
        target = check_output(path, (".npz",), "motion")
        names, fps = np.array(self.names), np.array(self.fps)
        np.savez(
            target, names=names, positions=self.positions, orientations=self.orientations, fps=fps
        )
        return target


def _check_finite(values: np.ndarray, names: tuple[str, ...], where: str, what: str) -> None:
    bad = np.argwhere(~np.isfinite(values).all(axis=-1))
    if bad.size:
        frame, key = bad[0]
        raise InvalidMotion(
            f"{where}: the {what} of {names[key]!r} at frame {frame} is not finite: "
            f"{values[frame, key].tolist()}"
        )


def normalized(quat: np.ndarray, names: tuple[str, ...], where: str) -> np.ndarray:
    """``quat (T, K, 4)`` scaled to unit norm; a non-finite or zero one raises
    :class:`qpik.InvalidMotion` naming the keypoint and frame."""
    _check_finite(quat, names, where, "quaternion")
    norms = np.linalg.norm(quat, axis=-1, keepdims=True)
    bad = np.argwhere(norms[..., 0] < 1e-9)
    if bad.size:
        frame, key = bad[0]
        raise InvalidMotion(f"{where}: the quaternion of {names[key]!r} at frame {frame} is zero")
    return quat / norms


def as_motion(
    names: tuple[str, ...],
    positions: npt.ArrayLike,
    orientations: npt.ArrayLike,
    fps: float,
    source: str,
) -> Motion:
    """A :class:`Motion` from loader arrays, quaternions normalised first."""
    quat = normalized(np.asarray(orientations, dtype=float), names, source)
    return Motion(names, np.asarray(positions, dtype=float), quat, fps, source)
