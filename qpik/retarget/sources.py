"""Reading a motion file of any supported format: :func:`load_motion`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np

from ..exceptions import InvalidMotion, InvalidParameter
from .bvh import load_bvh
from .deepmimic import load_deepmimic
from .motion import Motion, normalized

Format = Literal["deepmimic", "bvh", "npz"]
SUFFIXES: dict[str, Format] = {
    ".txt": "deepmimic",
    ".json": "deepmimic",
    ".bvh": "bvh",
    ".npz": "npz",
}


def load_motion(
    path: str | os.PathLike[str],
    *,
    format: Format | None = None,
    scale: float | None = None,
    up: Literal["y", "z"] | None = None,
) -> Motion:
    """Read a motion file.

    Args:
        path: A DeepMimic clip (``.txt`` JSON, as in ``pybullet_data/data/motions``), a BVH file
            (``.bvh``) or a keypoint archive (``.npz`` with ``names``, ``positions (T, K, 3)``,
            optional ``orientations (T, K, 4)`` ``[w, x, y, z]``, ``fps``; Z-up metres).
        format: ``"deepmimic"``, ``"bvh"`` or ``"npz"``; by default from the suffix.
        scale: BVH only: metres per file unit (default 0.01, centimetres as LAFAN1 and CMU).
        up: BVH only: the file's up axis, ``"y"`` (default) or ``"z"``.

    Returns:
        The :class:`Motion`; a file that cannot be read whole raises :class:`qpik.InvalidMotion`
        naming it and what is wrong.
    """
    file = Path(path)
    kind = format or SUFFIXES.get(file.suffix.lower())
    if kind not in ("deepmimic", "bvh", "npz"):
        raise InvalidParameter(
            f"cannot tell the motion format of {str(file)!r}: give format='deepmimic', 'bvh' or "
            f"'npz', or a file ending in {', '.join(SUFFIXES)}"
        )
    if not file.is_file():
        raise InvalidMotion(f"{file}: no such motion file")
    if kind != "bvh" and (scale is not None or up is not None):
        raise InvalidParameter(f"scale= and up= apply to BVH files only, not to {kind}")
    if kind == "deepmimic":
        return load_deepmimic(file)
    if kind == "bvh":
        return load_bvh(file, scale=0.01 if scale is None else scale, up=up or "y")
    return load_keypoints(file)


def load_keypoints(path: Path) -> Motion:
    """A keypoint ``.npz`` (see :func:`load_motion`) as a :class:`Motion`."""
    where = str(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    except (OSError, ValueError, EOFError) as error:
        raise InvalidMotion(f"{where}: not a readable .npz archive ({error})") from None
    missing = [key for key in ("names", "positions", "fps") if key not in arrays]
    if missing:
        raise InvalidMotion(
            f"{where}: the archive lacks {', '.join(missing)}; a keypoint motion holds names, "
            "positions (T, K, 3), fps and optionally orientations (T, K, 4)"
        )
    unknown = sorted(set(arrays) - {"names", "positions", "orientations", "fps"})
    if unknown:
        raise InvalidMotion(
            f"{where}: unknown arrays {', '.join(unknown)}; a keypoint motion holds names, "
            "positions, orientations and fps"
        )
    names = tuple(str(name) for name in np.atleast_1d(arrays["names"]))
    positions = np.asarray(arrays["positions"], dtype=float)
    if positions.ndim != 3 or positions.shape[1:] != (len(names), 3):
        raise InvalidMotion(
            f"{where}: positions must have shape (T, {len(names)}, 3) for {len(names)} names, "
            f"got {positions.shape}"
        )
    fps = np.asarray(arrays["fps"], dtype=float)
    if fps.shape not in ((), (1,)):
        raise InvalidMotion(f"{where}: fps must be one number, got shape {fps.shape}")
    oriented = "orientations" in arrays
    if oriented:
        orientations = np.asarray(arrays["orientations"], dtype=float)
        if orientations.shape != (*positions.shape[:2], 4):
            raise InvalidMotion(
                f"{where}: orientations must have shape {(*positions.shape[:2], 4)}, got "
                f"{orientations.shape}"
            )
        orientations = normalized(orientations, names, where)
    else:
        orientations = np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), (*positions.shape[:2], 4))
    return Motion(names, positions, orientations, float(fps.reshape(())), where, oriented)
