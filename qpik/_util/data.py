"""Where the files that ship with qpik live: inside the installed wheel, or in the source tree."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]


def data_dir(name: str) -> Path:
    """The bundled folder ``name`` ("robots", "tasks"): ``qpik/data/NAME`` in an installed wheel
    (CMakeLists.txt installs it there), the source tree's ``NAME/`` when editable."""
    wheel = _PACKAGE / "data" / name
    return wheel if wheel.is_dir() else _PACKAGE.parent / name
