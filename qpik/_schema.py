"""How a task or limit class is built from a scenario table: its keys, and its constructor."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import mujoco


def construct(cls: type, options: Mapping[str, Any], model: mujoco.MjModel) -> Any:
    """``cls(**options)``, with ``model`` passed first when the constructor takes one."""
    if "model" in inspect.signature(cls).parameters:
        return cls(model, **options)
    return cls(**options)
