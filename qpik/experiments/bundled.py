"""The scenario files that ship with qpik, found by name as bundled robots are."""

from __future__ import annotations

import tomllib
from pathlib import Path

from .._util.data import data_dir
from ..exceptions import ScenarioError

SCENARIOS_DIR = data_dir("tasks")
"""Bundled scenarios: ``qpik/data/tasks`` in the wheel, the source tree's ``tasks/`` when
editable."""


def bundled_scenarios() -> dict[str, str]:
    """Each bundled scenario's name (its file name without ``.toml``) and description, by name."""
    return {path.stem: describe(path) for path in sorted(SCENARIOS_DIR.glob("*.toml"))}


def describe(path: Path) -> str:
    """The ``description`` of the scenario file at ``path``, "" if it has none or cannot be
    read."""
    try:
        description = tomllib.loads(path.read_text()).get("description", "")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return ""
    return description if isinstance(description, str) else ""


def find_scenario(name_or_path: str | Path) -> Path:
    """The scenario file ``name_or_path`` names: a bundled scenario for a bare name without a
    suffix ("panda_reach"), unless such a file exists in the current folder; else the path.

    Raises:
        ScenarioError: for a bare name that is neither a file nor bundled; the message lists the
            bundled scenarios.
    """
    path = Path(name_or_path)
    if path.suffix or path.parent != Path(".") or path.is_file():
        return path
    bundled = SCENARIOS_DIR / f"{path.name}.toml"
    if not bundled.is_file():
        names = ", ".join(bundled_scenarios()) or "none"
        raise ScenarioError(
            f"no scenario file {str(path)!r} and no bundled scenario of that name; bundled: {names}"
        )
    return bundled
