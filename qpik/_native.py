"""The compiled core's extension module, loaded once: None where it cannot be used, and why."""

from __future__ import annotations

from typing import Any

import mujoco

_REINSTALL = "reinstall qpik: pip install -e . --force-reinstall --no-deps (or pip install qpik)"


def unusable(extension: Any, installed: int) -> str | None:
    """Why an imported core cannot be used with the installed MuJoCo, or None."""
    if extension.MUJOCO_HEADER_VERSION != installed:
        return (
            f"qpik's compiled core was built against MuJoCo {extension.MUJOCO_HEADER_VERSION}, "
            f"but MuJoCo {installed} is installed; {_REINSTALL}"
        )
    return None


core: Any = None
REASON: str | None = None
"""Why the compiled core cannot be used, or None."""
try:
    from . import _core as _extension
except ImportError as error:
    REASON = f"qpik's compiled core failed to import ({error}); {_REINSTALL}"
else:
    REASON = unusable(_extension, mujoco.mj_version())
    if REASON is None:
        core = _extension
AVAILABLE = core is not None
"""Whether the compiled core can be used; :data:`REASON` says why not."""
