"""Read-only state of tasks and limits: what a compiled plan copies cannot change behind it."""

from __future__ import annotations

from array import array
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt


def read_only(value: npt.ArrayLike) -> np.ndarray:
    """A read-only copy of ``value`` whose ``writeable`` flag cannot be set back to True: its
    memory is an immutable ``bytes`` object, so ``array.flags.writeable = True`` and any write
    into it raise ``ValueError``. (An array that owns its memory may be made writeable again.)"""
    array = np.asarray(value)
    return np.frombuffer(array.tobytes(), dtype=array.dtype).reshape(array.shape)


def read_only_floats(values: list[float]) -> np.ndarray:
    """:func:`read_only` of a list of floats, without numpy's conversion of a list."""
    return np.frombuffer(array("d", values).tobytes())


class ReadOnlyState:
    """The base of tasks and limits: ``model`` is set once, and read-only arrays stay read-only
    in copies and pickles.

    A compiled plan copies a task's or limit's settings when it is built, and its targets when
    :meth:`set_target` replaces them, so what it copied must not change in place. numpy's copies
    of an array are writeable whatever the original's flag: ``copy``, ``deepcopy`` and
    ``pickle`` would hand out targets, costs and indices open to edits; this records which
    attributes held read-only arrays and makes the copy's read-only (:func:`read_only`) again.
    """

    _model: mujoco.MjModel | None = None

    @property
    def model(self) -> mujoco.MjModel | None:
        """The model this was made for, or None for one that serves any model. Set once (by the
        constructor): make a new one for another model."""
        return self._model

    @model.setter
    def model(self, model: mujoco.MjModel | None) -> None:
        if self._model is not None and model is not self._model:
            name = type(self).__name__
            raise AttributeError(
                f"{name}.model is set once, when it is made: make a new {name} for another model"
            )
        self._model = model

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_read_only"] = tuple(
            name
            for name, value in state.items()
            if isinstance(value, np.ndarray) and not value.flags.writeable
        )
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        names = state.pop("_read_only", ())
        self.__dict__.update(state)
        for name in names:
            if state[name].flags.writeable:
                self.__dict__[name] = read_only(state[name])
