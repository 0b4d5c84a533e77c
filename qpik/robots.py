"""load_robot: a bundled robot by name, or any MJCF or URDF file by path."""

from __future__ import annotations

import os
import re
from pathlib import Path

import mujoco

from ._data import data_dir
from .exceptions import UnknownRobot

ROBOTS_DIR = data_dir("robots")
"""Bundled models: inside the installed wheel, or the source tree's ``robots/`` when editable."""


def bundled_robots() -> list[str]:
    """Names of the robots that ship with qpik."""
    return sorted(path.stem for path in ROBOTS_DIR.glob("*.xml"))


def load_robot(name_or_path: str | os.PathLike[str]) -> mujoco.MjModel:
    """Load a bundled robot by name ("panda", "ur5e", ...) or an MJCF (.xml) or URDF (.urdf) file.

    Mesh and asset paths in a file are resolved relative to that file; ``package://NAME/...``
    in a URDF is resolved to the nearest enclosing folder called ``NAME``.

    Raises:
        UnknownRobot: if the name is not bundled and no such file exists, or it fails to load.
    """
    path = _robot_path(name_or_path)
    try:
        if path.suffix.lower() == ".urdf":
            return mujoco.MjModel.from_xml_string(_urdf_for_mujoco(path))
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as error:
        raise UnknownRobot(f"MuJoCo could not load {str(path)!r}: {error}") from error


def robot_spec(name_or_path: str | os.PathLike[str]) -> mujoco.MjSpec:
    """The editable model (:class:`mujoco.MjSpec`) of a robot that :func:`load_robot` takes;
    ``spec.compile()`` gives its model, with what was added to the spec.

    Raises:
        UnknownRobot: as :func:`load_robot`.
    """
    path = _robot_path(name_or_path)
    try:
        if path.suffix.lower() == ".urdf":
            return mujoco.MjSpec.from_string(_urdf_for_mujoco(path))
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as error:
        raise UnknownRobot(f"MuJoCo could not load {str(path)!r}: {error}") from error


def _robot_path(name_or_path: str | os.PathLike[str]) -> Path:
    """The file of a bundled robot's name, or the checked path of a robot file."""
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
    return path


def _urdf_for_mujoco(path: Path) -> str:
    """The URDF's text with ``package://`` paths made absolute and MuJoCo told to keep paths."""
    text = path.read_text()
    folder = path.resolve().parent

    def resolve(match: re.Match[str]) -> str:
        package, rest = match.group(1), match.group(2)
        for parent in (folder, *folder.parents):
            if parent.name == package:
                return str(parent / rest)
            if (parent / package).is_dir():
                return str(parent / package / rest)
        return match.group(0)

    text = re.sub(r"package://([^/\"']+)/([^\"']+)", resolve, text)
    if "<mujoco>" not in text:
        compiler = f'<mujoco><compiler meshdir="{folder}" strippath="false"/></mujoco>'
        text = re.sub(r"(<robot\b[^>]*>)", lambda m: m.group(1) + compiler, text, count=1)
    return text
