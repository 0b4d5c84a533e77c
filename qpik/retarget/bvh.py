"""BVH motion capture files (HIERARCHY of joints with offsets and channels, MOTION frames)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..exceptions import InvalidMotion
from . import quaternion
from .motion import Motion, as_motion
from .skeleton import Skeleton, y_up_to_z_up

AXES = {
    "X": np.array([1.0, 0.0, 0.0]),
    "Y": np.array([0.0, 1.0, 0.0]),
    "Z": np.array([0.0, 0.0, 1.0]),
}
CHANNELS = {f"{axis}{kind}" for axis in AXES for kind in ("position", "rotation")}


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    first: int = 0  # the column of its first channel in a frame


def load_bvh(path: Path, *, scale: float = 0.01, up: Literal["y", "z"] = "y") -> Motion:
    """A BVH file as a :class:`Motion` of its joints and end sites (``PARENT_end``).

    Each joint's local rotation is the product of its rotation channels in the order the file
    lists them, ``R = R_c1(a1) R_c2(a2) R_c3(a3)`` (angles in degrees, intrinsic axes, as
    LAFAN1, CMU and Blender write them); a joint with position channels is translated by them
    instead of by its ``OFFSET``. Lengths are multiplied by ``scale`` [m per file unit]; a
    Y-up file (``up="y"``) is turned to Z-up by
    :func:`~qpik.retarget.skeleton.y_up_to_z_up`.
    """
    where = str(path)
    if not (np.isfinite(scale) and scale > 0):
        raise InvalidMotion(f"{where}: scale must be a positive number of metres, got {scale!r}")
    if up not in ("y", "z"):
        raise InvalidMotion(f"{where}: up must be 'y' or 'z', got {up!r}")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise InvalidMotion(f"{where}: not a text file") from None
    head, marker, body = text.partition("MOTION")
    if not marker:
        raise InvalidMotion(f"{where}: no MOTION section; a BVH file has HIERARCHY then MOTION")
    joints = _hierarchy(head.split(), where)
    width = sum(len(joint.channels) for joint in joints)
    values, frame_time = _frames(body, width, where)
    frames = len(values)
    names = tuple(joint.name for joint in joints)
    offsets = scale * np.array([joint.offset for joint in joints])
    translations = np.broadcast_to(offsets, (frames, len(joints), 3)).copy()
    local = np.tile([1.0, 0.0, 0.0, 0.0], (frames, len(joints), 1))
    for k, joint in enumerate(joints):
        for i, channel in enumerate(joint.channels):
            column = values[:, joint.first + i]
            axis = AXES[channel[0]]
            if channel.endswith("position"):
                translations[:, k, "XYZ".index(channel[0])] = scale * column
            else:
                turn = quaternion.about_axis(axis, np.radians(column))
                local[:, k] = quaternion.multiply(local[:, k], turn)
    skeleton = Skeleton(names, tuple(joint.parent for joint in joints), offsets)
    positions, orientations = skeleton.forward(translations[:, 0], local, translations)
    if up == "y":
        positions, orientations = y_up_to_z_up(positions, orientations)
    return as_motion(names, positions, orientations, 1.0 / frame_time, where)


def _hierarchy(tokens: list[str], where: str) -> list[_Joint]:
    """The joints of the HIERARCHY section, parents first, columns assigned in file order."""
    if not tokens or tokens[0] != "HIERARCHY":
        raise InvalidMotion(f"{where}: a BVH file starts with HIERARCHY")
    joints: list[_Joint] = []
    stack: list[int] = []  # the open joints
    column = 0
    position = 1
    try:
        while position < len(tokens):
            token = tokens[position]
            if token in ("ROOT", "JOINT"):
                if (token == "ROOT") != (not stack):
                    raise InvalidMotion(f"{where}: {token} {tokens[position + 1]} is misplaced")
                name = tokens[position + 1]
                joints.append(_Joint(name, stack[-1] if stack else -1, np.zeros(3)))
                position += 2
            elif token == "End":
                parent = joints[stack[-1]].name
                joints.append(_Joint(f"{parent}_end", stack[-1], np.zeros(3)))
                position += 2  # "End Site"
            elif token == "{":
                stack.append(len(joints) - 1)
                position += 1
            elif token == "}":
                stack.pop()
                position += 1
            elif token == "OFFSET":
                joints[stack[-1]].offset = np.array(tokens[position + 1 : position + 4], float)
                position += 4
            elif token == "CHANNELS":
                count = int(tokens[position + 1])
                channels = tokens[position + 2 : position + 2 + count]
                unknown = [channel for channel in channels if channel not in CHANNELS]
                if unknown or len(channels) != count:
                    raise InvalidMotion(
                        f"{where}: joint {joints[stack[-1]].name!r} has channels {channels}; "
                        f"valid ones are {', '.join(sorted(CHANNELS))}"
                    )
                joints[stack[-1]].channels = channels
                joints[stack[-1]].first = column
                column += count
                position += 2 + count
            else:
                raise InvalidMotion(f"{where}: unexpected {token!r} in the HIERARCHY section")
    except (IndexError, ValueError):
        raise InvalidMotion(f"{where}: the HIERARCHY section is malformed or cut short") from None
    if stack or not joints:
        raise InvalidMotion(f"{where}: the HIERARCHY section's braces do not balance")
    names = [joint.name for joint in joints]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise InvalidMotion(f"{where}: joint names repeat: {', '.join(repeated)}")
    return joints


def _frames(body: str, width: int, where: str) -> tuple[np.ndarray, float]:
    """The ``(T, width)`` channel values and the frame time [s] of the MOTION section."""
    lines = [line.strip() for line in body.strip().splitlines() if line.strip()]
    try:
        key, count = lines[0].split(":")
        time_key, frame_time = lines[1].split(":")
        declared, step = int(count), float(frame_time)
    except (IndexError, ValueError):
        raise InvalidMotion(
            f"{where}: the MOTION section must start with 'Frames: N' and 'Frame Time: SECONDS'"
        ) from None
    if key.strip() != "Frames" or time_key.strip() != "Frame Time":
        raise InvalidMotion(f"{where}: expected 'Frames:' and 'Frame Time:', got {lines[:2]}")
    if not (np.isfinite(step) and step > 0) or declared < 1:
        raise InvalidMotion(f"{where}: {declared} frames of {step} s: both must be positive")
    rows = lines[2:]
    if len(rows) != declared:
        raise InvalidMotion(f"{where}: 'Frames: {declared}' but the file holds {len(rows)} frames")
    try:
        values = np.array([[float(value) for value in row.split()] for row in rows])
    except ValueError:
        raise InvalidMotion(
            f"{where}: some frames hold other than {width} numbers (one per channel)"
        ) from None
    if values.ndim != 2 or values.shape[1] != width:
        raise InvalidMotion(
            f"{where}: some frames hold other than {width} numbers (one per channel)"
        )
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        raise InvalidMotion(f"{where}: frame {bad[0][0]} holds a non-finite value")
    return values, step
