"""DeepMimic clips (``pybullet_data/data/motions``) on the skeleton of pybullet_data's
``humanoid/humanoid.urdf``."""

from __future__ import annotations

import functools
import json
import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InvalidMotion, MissingDependency
from . import quaternion
from .motion import Motion, as_motion, normalized
from .skeleton import Skeleton, y_up_to_z_up

MOTIONS_EXTRA = "install qpik's 'motions' extra (pip install 'qpik[motions]', which adds pybullet)"

URDF_SCALE = 0.25
"""humanoid.urdf is authored at 4× scale; pybullet's DeepMimic environment loads it at 0.25."""

JOINT_ORDER = (
    "chest",
    "neck",
    "right_hip",
    "right_knee",
    "right_ankle",
    "right_shoulder",
    "right_elbow",
    "left_hip",
    "left_knee",
    "left_ankle",
    "left_shoulder",
    "left_elbow",
)
"""The joints of a frame after its duration, root position (3) and root rotation (4), in the
order pybullet's DeepMimic pose interpolator reads them: a spherical joint as a quaternion
``[w, x, y, z]``, a revolute one as an angle [rad] about its URDF axis."""


def pybullet_data_dir() -> Path:
    """The installed ``pybullet_data`` folder; :class:`qpik.MissingDependency` without it."""
    try:
        import pybullet_data
    except ImportError as missing:
        raise MissingDependency(
            f"the DeepMimic clips need pybullet_data: {MOTIONS_EXTRA}"
        ) from missing
    return Path(pybullet_data.getDataPath())


def deepmimic_clips() -> list[Path]:
    """The DeepMimic humanoid clips pybullet_data ships (``data/motions/humanoid3d_*.txt`` and
    ``data/motions/walker/*.txt``), sorted by name."""
    motions = pybullet_data_dir() / "data" / "motions"
    return sorted([*motions.glob("humanoid3d_*.txt"), *motions.glob("walker/*.txt")])


@dataclass(frozen=True)
class DeepMimicSkeleton:
    """DeepMimic's humanoid read from pybullet_data's URDF, in [m] and its own Y-up world.

    Attributes:
        skeleton: The links as a :class:`Skeleton` (``root`` first, the wrists included).
        kinds: Each non-root link's joint type: ``"spherical"``, ``"revolute"`` or ``"fixed"``.
        axes: Each revolute joint's unit axis in its parent's frame.
    """

    skeleton: Skeleton
    kinds: dict[str, str]
    axes: dict[str, np.ndarray]

    def layout(self) -> list[tuple[str, int]]:
        """The fields of a frame and their widths, in file order."""
        fields = [("duration", 1), ("root position", 3), ("root rotation", 4)]
        return fields + [
            (name, 4 if self.kinds[name] == "spherical" else 1) for name in JOINT_ORDER
        ]


@functools.cache
def humanoid_skeleton() -> DeepMimicSkeleton:
    """The skeleton of ``pybullet_data/humanoid/humanoid.urdf`` scaled by :data:`URDF_SCALE`:
    every joint's ``origin xyz`` (its ``rpy`` must be zero, as they all are, so that a joint
    frame is its parent's frame moved) and each revolute joint's ``axis``."""
    urdf = pybullet_data_dir() / "humanoid" / "humanoid.urdf"
    root = ElementTree.fromstring(urdf.read_bytes().replace(b"\0", b""))  # it ends in a NUL byte
    names, parents, offsets = ["root"], [-1], [np.zeros(3)]
    kinds: dict[str, str] = {}
    axes: dict[str, np.ndarray] = {}
    pending = [
        joint for joint in root.iter("joint") if _attribute(joint, "child", "link") != "root"
    ]
    while pending:  # parents before children
        placed = [joint for joint in pending if _attribute(joint, "parent", "link") in names]
        if not placed:
            raise InvalidMotion(
                f"{urdf}: joints {[j.get('name') for j in pending]} hang off no link"
            )
        for joint in placed:
            pending.remove(joint)
            child = _attribute(joint, "child", "link")
            xyz = _attribute(joint, "origin", "xyz") or "0 0 0"
            if np.any(np.array((_attribute(joint, "origin", "rpy") or "0 0 0").split(), float)):
                raise InvalidMotion(f"{urdf}: joint {joint.get('name')!r} turns its frame (rpy)")
            names.append(child)
            parents.append(names.index(_attribute(joint, "parent", "link")))
            offsets.append(URDF_SCALE * np.array(xyz.split(), dtype=float))
            kinds[child] = joint.get("type", "fixed")
            if kinds[child] == "revolute":
                direction = np.array((_attribute(joint, "axis", "xyz") or "1 0 0").split(), float)
                axes[child] = direction / np.linalg.norm(direction)
    missing = [name for name in JOINT_ORDER if name not in kinds]
    if missing:
        raise InvalidMotion(f"{urdf}: the DeepMimic joints {', '.join(missing)} are missing")
    skeleton = Skeleton(tuple(names), tuple(parents), np.array(offsets))
    return DeepMimicSkeleton(skeleton, kinds, axes)


def _attribute(element: ElementTree.Element, tag: str, key: str) -> str:
    found = element.find(tag)
    return "" if found is None else found.get(key, "")


def load_deepmimic(path: Path) -> Motion:
    """A DeepMimic clip as a :class:`Motion` of the URDF's links, in the Z-up world.

    Each frame is ``[duration, root position (3), root rotation (4, w x y z), joints...]`` (see
    :data:`JOINT_ORDER`), Y-up. Forward kinematics of :func:`humanoid_skeleton` gives each
    link's world pose, turned to Z-up by :func:`~qpik.retarget.skeleton.y_up_to_z_up`. Frames
    whose durations differ (a frame held twice as long) are resampled, joint rotations by slerp,
    onto the clip's most common step, so that bones stay rigid; a last duration of 0 is ignored.
    """
    where = str(path)
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        detail = (
            f"{error.msg} at line {error.lineno}, column {error.colno}"
            if isinstance(error, json.JSONDecodeError)
            else "not text"
        )
        raise InvalidMotion(
            f"{where}: not valid JSON ({detail}); a DeepMimic clip is a JSON object with 'Frames'"
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("Frames"), list) or not data["Frames"]:
        raise InvalidMotion(
            f"{where}: a DeepMimic clip is a JSON object whose 'Frames' is a non-empty list"
        )
    body = humanoid_skeleton()
    layout = body.layout()
    values = _frames(data["Frames"], layout, where)
    columns = np.cumsum([0] + [width for _, width in layout])
    fields = {name: values[:, columns[i] : columns[i + 1]] for i, (name, _) in enumerate(layout)}
    names = body.skeleton.names
    local = np.tile([1.0, 0.0, 0.0, 0.0], (len(values), len(names), 1))
    local[:, 0] = fields["root rotation"]
    for k, name in enumerate(names[1:], start=1):
        if body.kinds[name] == "spherical":
            local[:, k] = fields[name]
        elif body.kinds[name] == "revolute":
            local[:, k] = quaternion.about_axis(body.axes[name], fields[name][:, 0])
    local = normalized(local, names, where)
    root, local, fps = _uniform(fields["duration"][:, 0], fields["root position"], local, where)
    positions, orientations = body.skeleton.forward(root, local)
    positions, orientations = y_up_to_z_up(positions, orientations)
    return as_motion(names, positions, orientations, fps, where)


def _frames(frames: list[Any], layout: list[tuple[str, int]], where: str) -> np.ndarray:
    width = sum(size for _, size in layout)
    for index, frame in enumerate(frames):
        if not isinstance(frame, list):
            raise InvalidMotion(f"{where}: frame {index} is not a list of numbers")
        if len(frame) != width:
            ends = np.cumsum([size for _, size in layout])
            short = [name for (name, _), end in zip(layout, ends, strict=True) if end > len(frame)]
            what = f"it ends inside or before {short[0]!r}" if short else "it has extra values"
            raise InvalidMotion(
                f"{where}: frame {index} has {len(frame)} values, a DeepMimic humanoid frame has "
                f"{width} ({', '.join(f'{name} {size}' for name, size in layout)}): {what}"
            )
    values = np.array(frames)
    if values.dtype.kind not in "iuf":
        raise InvalidMotion(f"{where}: the frames hold values that are not numbers")
    values = values.astype(float)
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        index, column = bad[0]
        ends = np.cumsum([size for _, size in layout])
        name = layout[int(np.searchsorted(ends, column, side="right"))][0]
        raise InvalidMotion(f"{where}: frame {index}: {name!r} holds a non-finite value")
    return values


def _uniform(
    durations: np.ndarray, root: np.ndarray, local: np.ndarray, where: str
) -> tuple[np.ndarray, np.ndarray, float]:
    """Frames on a uniform grid of the most common positive duration ``h``: source times
    ``t_i = Σ_{j<i} d_j``, grid times ``j h ≤ t_{T−1}``; root positions interpolated linearly,
    joint rotations by slerp."""
    steps = durations[:-1] if len(durations) > 1 else durations
    if np.any(durations < 0):
        raise InvalidMotion(
            f"{where}: frame {int(np.argmax(durations < 0))} has a negative duration"
        )
    positive = steps[steps > 0]
    if not positive.size:
        raise InvalidMotion(f"{where}: no frame has a positive duration, so the clip has no rate")
    values, counts = np.unique(np.round(positive, 9), return_counts=True)
    step = float(values[np.argmax(counts)])
    if np.allclose(steps, step, rtol=0, atol=1e-9):
        return root, local, 1.0 / step
    times = np.concatenate([[0.0], np.cumsum(steps)])
    grid = np.arange(math.floor(times[-1] / step + 1e-6) + 1) * step
    lower = np.clip(np.searchsorted(times, grid, side="right") - 1, 0, len(times) - 2)
    span = times[lower + 1] - times[lower]
    alpha = np.where(span > 0, (grid - times[lower]) / np.where(span > 0, span, 1.0), 0.0)
    alpha = np.clip(alpha, 0.0, 1.0)
    root = (1 - alpha[:, None]) * root[lower] + alpha[:, None] * root[lower + 1]
    local = quaternion.slerp(local[lower], local[lower + 1], alpha[:, None])
    return root, local, 1.0 / step
