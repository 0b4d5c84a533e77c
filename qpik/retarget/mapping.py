"""Which robot body follows which human body: GMR's ``ik_configs/*.json``, or the same in TOML."""

from __future__ import annotations

import json
import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from ..exceptions import InvalidMapping
from . import quaternion
from .motion import Motion

BUNDLED = Path(__file__).resolve().parent / "mappings"
"""The mappings that ship with qpik (package data: in the wheel and in an editable checkout)."""

KEYS = {
    "robot_root_name": "the robot's root body",
    "human_root_name": "the motion's root keypoint",
    "ground_height": "the source's floor height [m] (default 0)",
    "human_height_assumption": "the height [m] the scales were chosen for (optional)",
    "human_scale_table": "human body -> scale about the root (default 1)",
    "ik_match_table1": "stage 1: robot body -> [human body, position weight, rotation weight, "
    "position offset (3), rotation offset (4, w x y z)]",
    "ik_match_table2": "stage 2, the same layout (optional)",
    "use_ik_match_table1": "whether stage 1 runs (default true)",
    "use_ik_match_table2": "whether stage 2 runs (default true)",
}
REQUIRED = ("robot_root_name", "human_root_name", "ik_match_table1")


class Entry(NamedTuple):
    """One robot body's target: a human body's pose, offset in its own frame.

    Attributes:
        robot_body: The robot body that follows.
        human_body: The motion keypoint it follows.
        position_weight: Cost of the position error (GMR's ``pos weight``).
        rotation_weight: Cost of the orientation error (GMR's ``rot weight``).
        position_offset: ``(3,)`` in [m], in the human body's frame after the rotation offset.
        rotation_offset: ``(4,)`` unit quaternion ``[w, x, y, z]``, applied on the right.
    """

    robot_body: str
    human_body: str
    position_weight: float
    rotation_weight: float
    position_offset: np.ndarray
    rotation_offset: np.ndarray


@dataclass(frozen=True)
class Mapping:
    """A retargeting mapping (read it with :func:`load_mapping`).

    Attributes:
        robot_root: The robot's root body (GMR's ``robot_root_name``).
        human_root: The motion's root keypoint (``human_root_name``).
        ground_height: The source's floor height ``g`` in [m] (``ground_height``).
        human_height: The human height [m] the scales assume (``human_height_assumption``), or
            None.
        scale: Human body → scale ``s_b`` about the root (``human_scale_table``); a body it
            lacks has scale 1.
        tables: The stages that run, in order (``ik_match_table1``, then ``ik_match_table2``,
            each where its ``use_ik_match_table*`` is true), each a tuple of :class:`Entry`;
            entries whose two weights are 0 are left out, as GMR makes no task of them.
        source: The file, or a label.
    """

    robot_root: str
    human_root: str
    ground_height: float
    human_height: float | None
    scale: dict[str, float]
    tables: tuple[tuple[Entry, ...], ...]
    source: str = "mapping"

    @property
    def human_bodies(self) -> tuple[str, ...]:
        """Every human body the mapping reads, the root first, each once."""
        names = [self.human_root] + [entry.human_body for table in self.tables for entry in table]
        return tuple(dict.fromkeys(names))

    @property
    def robot_bodies(self) -> tuple[str, ...]:
        """Every robot body the mapping moves, the root first, each once."""
        names = [self.robot_root] + [entry.robot_body for table in self.tables for entry in table]
        return tuple(dict.fromkeys(names))

    def check_model(self, model: mujoco.MjModel) -> None:
        """Raise :class:`qpik.InvalidMapping` if ``model`` lacks a robot body of the mapping."""
        bodies = {model.body(i).name for i in range(model.nbody)}
        missing = [name for name in self.robot_bodies if name not in bodies]
        if missing:
            raise InvalidMapping(
                f"{self.source}: the robot has no body {', '.join(map(repr, missing))}; its "
                f"bodies are: {', '.join(sorted(bodies - {'world'}))}"
            )

    def check_motion(self, motion: Motion) -> None:
        """Raise :class:`qpik.InvalidMapping` if ``motion`` lacks a human body of the mapping."""
        missing = [name for name in self.human_bodies if name not in motion.names]
        if missing:
            raise InvalidMapping(
                f"{self.source}: the motion {motion.source} has no keypoint "
                f"{', '.join(map(repr, missing))}; its keypoints are: {', '.join(motion.names)}"
            )

    def scaled(self, motion: Motion, *, height: float | None = None) -> Motion:
        """The motion scaled to the robot, as GMR scales it, every keypoint kept.

        With root position ``p_r``, scales ``s_b`` (``s_r`` the root's) and ground ``g``:

        .. math::

            p_r' = s_r p_r - g e_z, \\qquad p_b' = s_b (p_b - p_r) + s_r p_r - g e_z

        orientations unchanged. ``height`` [m], the performer's actual height, multiplies every
        scale by ``height / human_height`` (GMR's ``actual_human_height``). GMR subtracts ``g``
        inside each body's position offset (so it turns with the body); here it is a shift of
        the world, the same where ``g = 0`` (as in all of GMR's configs).
        """
        self.check_motion(motion)
        ratio = 1.0
        if height is not None:
            if self.human_height is None:
                raise InvalidMapping(
                    f"{self.source}: height= needs the mapping's human_height_assumption"
                )
            if not (math.isfinite(height) and height > 0):
                raise InvalidMapping(f"height must be a positive number of metres, got {height!r}")
            ratio = height / self.human_height
        factors = ratio * np.array([self.scale.get(name, 1.0) for name in motion.names])
        root = motion.positions[:, motion.index(self.human_root)]
        root_scaled = factors[motion.index(self.human_root)] * root
        positions = (
            factors[None, :, None] * (motion.positions - root[:, None]) + root_scaled[:, None]
        )
        positions[..., 2] -= self.ground_height
        return Motion(
            motion.names, positions, motion.orientations, motion.fps, motion.source, motion.oriented
        )

    def targets(self, motion: Motion, stage: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The world targets of stage ``stage``'s entries over a (scaled) motion.

        For an entry on human body ``b`` with offsets ``t``, ``r``: ``q = q_b ⊗ r`` and
        ``p = p_b + R(q) t``, as GMR offsets its human data. Returns positions ``(T, E, 3)``
        and orientations ``(T, E, 4)`` ``[w, x, y, z]`` for the ``E`` entries of the stage.
        """
        table = self.tables[stage]
        columns = [motion.index(entry.human_body) for entry in table]
        rotation = np.array([entry.rotation_offset for entry in table])
        offset = np.array([entry.position_offset for entry in table])
        turned = quaternion.multiply(motion.orientations[:, columns], rotation[None])
        moved = np.einsum("teij,ej->tei", quaternion.to_matrix(turned), offset)
        return motion.positions[:, columns] + moved, turned


def bundled_mappings() -> list[str]:
    """The names of the mappings that ship with qpik."""
    return sorted(path.stem for path in BUNDLED.glob("*.toml"))


def load_mapping(
    path_or_name: str | os.PathLike[str], *, model: mujoco.MjModel | None = None
) -> Mapping:
    """Read a mapping: a GMR ``ik_config`` JSON file as it is, the same keys in TOML, or the
    name of a bundled mapping (:func:`bundled_mappings`, e.g. ``"deepmimic_to_humanoid"``).

    Keys (see :data:`KEYS`): ``robot_root_name``, ``human_root_name``, ``ik_match_table1``
    required; ``ground_height``, ``human_height_assumption``, ``human_scale_table``,
    ``ik_match_table2``, ``use_ik_match_table1``, ``use_ik_match_table2`` optional. An unknown
    key, a malformed entry, or (given ``model``) a robot body the model lacks raises
    :class:`qpik.InvalidMapping` naming the file.
    """
    path = Path(path_or_name)
    if not path.is_file() and (BUNDLED / f"{path_or_name}.toml").is_file():
        path = BUNDLED / f"{path_or_name}.toml"
    where = str(path)
    if not path.is_file():
        raise InvalidMapping(
            f"{where}: no such mapping file, nor a bundled mapping; the bundled ones are: "
            + ", ".join(bundled_mappings())
        )
    try:
        if path.suffix.lower() == ".toml":
            data = tomllib.loads(path.read_text())
        else:
            data = json.loads(path.read_text())
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InvalidMapping(f"{where}: not valid {path.suffix[1:] or 'JSON'} ({error})") from None
    mapping = parse_mapping(data, where)
    if model is not None:
        mapping.check_model(model)
    return mapping


def parse_mapping(data: Any, where: str = "mapping") -> Mapping:
    """A :class:`Mapping` from the decoded keys of an ``ik_config`` (see :func:`load_mapping`)."""
    if not isinstance(data, dict):
        raise InvalidMapping(f"{where}: a mapping is a table of keys, got {type(data).__name__}")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise InvalidMapping(
            f"{where}: unknown keys {', '.join(unknown)}; the keys are: "
            + "; ".join(f"{key} ({meaning})" for key, meaning in KEYS.items())
        )
    missing = [key for key in REQUIRED if key not in data]
    if missing:
        raise InvalidMapping(f"{where}: missing {', '.join(missing)}")
    robot_root = _name(data["robot_root_name"], "robot_root_name", where)
    human_root = _name(data["human_root_name"], "human_root_name", where)
    ground = _number(data.get("ground_height", 0.0), "ground_height", where)
    height = data.get("human_height_assumption")
    if height is not None:
        height = _number(height, "human_height_assumption", where, positive=True)
    scales = data.get("human_scale_table", {})
    if not isinstance(scales, dict):
        raise InvalidMapping(f"{where}: human_scale_table must map human bodies to numbers")
    scale = {
        _name(name, "human_scale_table", where): _number(
            value, f"human_scale_table[{name!r}]", where, positive=True
        )
        for name, value in scales.items()
    }
    tables = []
    for number in (1, 2):
        key = f"ik_match_table{number}"
        use = data.get(f"use_ik_match_table{number}", True)
        if not isinstance(use, bool):
            raise InvalidMapping(f"{where}: use_ik_match_table{number} must be true or false")
        if key in data and use:
            tables.append(_table(data[key], key, where))
    if not tables:
        raise InvalidMapping(f"{where}: no ik_match_table is in use")
    return Mapping(robot_root, human_root, ground, height, scale, tuple(tables), where)


def _table(table: Any, key: str, where: str) -> tuple[Entry, ...]:
    if not isinstance(table, dict):
        raise InvalidMapping(f"{where}: {key} must map robot bodies to entries")
    entries = []
    for robot_body, entry in table.items():
        label = f"{key}[{robot_body!r}]"
        if not isinstance(entry, list) or len(entry) != 5:
            raise InvalidMapping(
                f"{where}: {label} must be [human body, position weight, rotation weight, "
                f"position offset (3), rotation offset (4, w x y z)], got {entry!r}"
            )
        human, position_weight, rotation_weight, offset, rotation = entry
        position_weight = _number(position_weight, f"{label}'s position weight", where)
        rotation_weight = _number(rotation_weight, f"{label}'s rotation weight", where)
        if position_weight < 0 or rotation_weight < 0:
            raise InvalidMapping(f"{where}: {label}'s weights must be >= 0")
        offset_array = _vector(offset, 3, f"{label}'s position offset", where)
        rotation_array = _vector(rotation, 4, f"{label}'s rotation offset", where)
        norm = float(np.linalg.norm(rotation_array))
        if norm < 1e-9:
            raise InvalidMapping(f"{where}: {label}'s rotation offset is a zero quaternion")
        if position_weight == 0 and rotation_weight == 0:
            continue
        entries.append(
            Entry(
                _name(robot_body, key, where),
                _name(human, label, where),
                position_weight,
                rotation_weight,
                offset_array,
                rotation_array / norm,
            )
        )
    return tuple(entries)


def _name(value: Any, what: str, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise InvalidMapping(f"{where}: {what} must be a body name, got {value!r}")
    return value


def _number(value: Any, what: str, where: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidMapping(f"{where}: {what} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise InvalidMapping(f"{where}: {what} must be positive, got {value!r}")
    return float(value)


def _vector(value: Any, size: int, what: str, where: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != size:
        raise InvalidMapping(f"{where}: {what} must be {size} numbers, got {value!r}")
    return np.array([_number(item, what, where) for item in value])
