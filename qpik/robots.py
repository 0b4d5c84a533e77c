"""load_robot: a bundled robot by name, or any MJCF or URDF file by path."""

from __future__ import annotations

import html
import math
import os
import re
from pathlib import Path
from xml.etree import ElementTree

import mujoco

from ._util.data import data_dir
from .exceptions import UnknownRobot
from .limits.joint_velocity import CUSTOM_PREFIX

ROBOTS_DIR = data_dir("robots")
"""Bundled models: inside the installed wheel, or the source tree's ``robots/`` when editable."""


def bundled_robots() -> list[str]:
    """Names of the robots that ship with qpik."""
    return sorted(path.stem for path in ROBOTS_DIR.glob("*.xml"))


def load_robot(name_or_path: str | os.PathLike[str]) -> mujoco.MjModel:
    """Load a bundled robot by name ("panda", "ur5e", ...) or an MJCF (.xml) or URDF (.urdf) file.

    Mesh and asset paths in a file are resolved relative to that file; ``package://NAME/...``
    in a URDF is resolved to the nearest enclosing folder called ``NAME`` (see
    :func:`robot_spec`). A file is read up to its first NUL byte, as MuJoCo reads it.

    Raises:
        UnknownRobot: if the name is not bundled and no such file exists, or it fails to load.
    """
    spec, path = _spec(name_or_path)
    try:
        return spec.compile()
    except ValueError as error:
        raise UnknownRobot(f"MuJoCo could not load {str(path)!r}: {error}") from error


def robot_spec(name_or_path: str | os.PathLike[str]) -> mujoco.MjSpec:
    """The editable model (:class:`mujoco.MjSpec`) of a robot that :func:`load_robot` takes;
    ``spec.compile()`` gives its model, with what was added to the spec.

    Raises:
        UnknownRobot: as :func:`load_robot`.
    """
    return _spec(name_or_path)[0]


def _spec(name_or_path: str | os.PathLike[str]) -> tuple[mujoco.MjSpec, Path]:
    """The spec of a bundled robot's name or of a robot file, and the file's path."""
    if not isinstance(name_or_path, str | os.PathLike):
        raise UnknownRobot(f"a robot is a bundled name or a file path, got {name_or_path!r}")
    path = Path(name_or_path)
    if path.suffix == "" and path.parent == Path("."):
        path = ROBOTS_DIR / f"{path.name}.xml"
        if not path.is_file():
            raise UnknownRobot(
                f"no bundled robot {str(name_or_path)!r}; bundled: {bundled_robots()}"
            )
    if not path.is_file():
        raise UnknownRobot(
            f"no robot file {str(path)!r}; give an MJCF/URDF path or one of {bundled_robots()}"
        )
    try:
        if path.suffix.lower() == ".urdf":
            return _urdf_spec(path), path
        return mujoco.MjSpec.from_file(str(path)), path
    except (ValueError, ElementTree.ParseError) as error:
        raise UnknownRobot(f"MuJoCo could not load {str(path)!r}: {error}") from error


def _urdf_spec(path: Path) -> mujoco.MjSpec:
    """The spec of a URDF, keeping its fixed links as bodies and its joints' speed limits.

    ``package://`` paths are made absolute. Unless the URDF's own ``<mujoco><compiler>`` says
    otherwise, meshes are found relative to the file, their paths are kept, and fixed links are
    not fused into their parents (``fusestatic="false"``), so a tool frame such as a TCP link
    stays a body. Each revolute, continuous or prismatic joint's ``<limit velocity="...">``
    (> 0) becomes the model's ``max_velocity:JOINT`` numeric, read by
    :class:`qpik.JointVelocityLimit`. The file is read up to its first NUL byte, as MuJoCo
    reads it (pybullet_data's ``humanoid/humanoid.urdf`` ends in one).
    """
    text = path.read_text().partition("\0")[0]
    folder = path.resolve().parent

    def resolve(match: re.Match[str]) -> str:
        package, rest = match.group(1), match.group(2)
        for parent in (folder, *folder.parents):
            if parent.name == package:
                return html.escape(str(parent / rest))
            if (parent / package).is_dir():
                return html.escape(str(parent / package / rest))
        return match.group(0)

    text = re.sub(r"package://([^/\"']+)/([^\"']+)", resolve, text)
    root = ElementTree.fromstring(text)
    compiler = root.find("mujoco/compiler")
    given = compiler.attrib if compiler is not None else {}
    spec = mujoco.MjSpec.from_string(text)
    if "meshdir" not in given:
        spec.meshdir = str(folder)
    elif not Path(spec.meshdir).is_absolute():
        spec.meshdir = str(folder / spec.meshdir)
    if "strippath" not in given:
        spec.strippath = False
    if "fusestatic" not in given:
        spec.compiler.fusestatic = False
    numerics = {numeric.name for numeric in spec.numerics}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        name = joint.get("name")
        if joint.get("type") not in _MOVING or limit is None or name is None:
            continue
        try:
            velocity = float(limit.get("velocity", "0"))
        except ValueError:
            continue
        key = f"{CUSTOM_PREFIX}{name}"
        if velocity > 0.0 and math.isfinite(velocity) and key not in numerics:
            spec.add_numeric(name=key, data=[velocity])
    return spec


_MOVING = ("revolute", "continuous", "prismatic")
