"""How a task or limit class is built from a scenario table: its keys, and its constructor."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco


class ScenarioSchema:
    """What scenario files may say of a class: its ``type`` name and its keys.

    A subclass that sets :attr:`scenario_type` is entered in its root class's ``registry`` (the
    tasks' or the limits') when it is defined, so a scenario file can name it.
    """

    registry: ClassVar[dict[str, type]]
    """The root class's classes by their scenario ``type``."""

    scenario_type: ClassVar[str | None] = None
    """The class's ``type`` in scenario files, or None for a class they cannot name."""

    scenario_keys: ClassVar[Mapping[str, Any]] = {}
    """The keys a scenario table of this class may hold besides ``type``, each with its accepted
    TOML type or tuple of types (``float`` accepts integers too)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "registry" not in cls.__dict__ and cls.__dict__.get("scenario_type"):
            cls.registry[cls.__dict__["scenario_type"]] = cls


def construct(cls: type, options: Mapping[str, Any], model: mujoco.MjModel) -> Any:
    """``cls(**options)``, with ``model`` passed first when the constructor takes one."""
    if "model" in inspect.signature(cls).parameters:
        return cls(model, **options)
    return cls(**options)
