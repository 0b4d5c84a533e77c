"""Checks of user input, shared by the constructors and setters of the public API."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidParameter, InvalidShape, NonFiniteValue

LARGEST = 1e100
"""Largest magnitude accepted for any number: beyond it squares overflow and nothing is physical."""

SMALLEST_DT = 1e-9
"""Shortest timestep [s]: below it speeds ``dq / dt`` overflow."""

LARGEST_COUNT = 2**31 - 1
"""Largest count accepted (steps, iterations, restarts): the compiled core counts in C ints."""


def finite_array(value: npt.ArrayLike, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a new float array of ``shape``, rejecting NaN and infinity."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as error:
        raise InvalidShape(f"{name} must be numeric with shape {shape}, got {value!r}") from error
    if array.shape != shape:
        raise InvalidShape(f"{name} must have shape {shape}, got shape {array.shape}")
    if array.size and not np.abs(array).max() <= LARGEST:  # also False for NaN
        if not np.isfinite(array).all():
            raise NonFiniteValue(f"{name} must be finite, got {array}")
        raise NonFiniteValue(f"{name} must be at most {LARGEST:g} in magnitude, got {array}")
    return array


def finite_rows(values: np.ndarray, shape: tuple[int, ...]) -> bool:
    """Whether a float array holds rows that :func:`finite_array` accepts with ``shape``."""
    return values.shape[1:] == shape and (values.size == 0 or np.abs(values).max() <= LARGEST)


def cost_vector(value: npt.ArrayLike, name: str, size: int) -> np.ndarray:
    """Return a cost given as a scalar or ``size`` values, as a non-negative ``(size,)`` array."""
    values: npt.ArrayLike = np.full(size, value) if np.ndim(value) == 0 else value
    array = finite_array(values, name, (size,))
    if np.any(array < 0.0):
        raise InvalidParameter(f"{name} must be >= 0, got {array}")
    return array


def cost_values(value: npt.ArrayLike, name: str, size: int) -> list[float]:
    """:func:`cost_vector`'s check, as a list; a Python float or int in range is taken without
    numpy (a loop may set a cost every step)."""
    if (type(value) is float or type(value) is int) and 0.0 <= value <= LARGEST:
        return [float(value)] * size
    values: list[float] = cost_vector(value, name, size).tolist()
    return values


def unit_vector(value: npt.ArrayLike, name: str) -> np.ndarray:
    """Return a nonzero ``(3,)`` vector scaled to unit length (a direction, an axis)."""
    array = finite_array(value, name, (3,))
    norm = float(np.linalg.norm(array))
    if norm == 0.0:
        raise InvalidParameter(f"{name} must be a nonzero 3-vector (a direction), got {array}")
    return array / norm


def positive(value: float, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float after checking it is finite and > 0 (or >= 0)."""
    number = scalar(value, name)
    if number < 0.0 or (number == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidParameter(f"{name} must be {bound}, got {number}")
    return number


def gain(value: float, name: str = "gain") -> float:
    """Return a task or limit gain after checking it lies in (0, 1]."""
    number = scalar(value, name)
    if not 0.0 < number <= 1.0:
        raise InvalidParameter(f"{name} must be in (0, 1], got {number}")
    return number


def scalar(value: float, name: str) -> float:
    """Return ``value`` as a finite float."""
    if isinstance(value, bool | str | bytes):
        raise InvalidParameter(f"{name} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError) as error:
        raise InvalidParameter(f"{name} must be a number, got {value!r}") from error
    if not math.isfinite(number):
        raise NonFiniteValue(f"{name} must be finite, got {number}")
    if abs(number) > LARGEST:
        raise NonFiniteValue(f"{name} must be at most {LARGEST:g} in magnitude, got {number}")
    return number


def count(value: int, name: str) -> int:
    """Return a count (of steps, iterations, restarts) after checking it is an int in
    ``[0, LARGEST_COUNT]``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InvalidParameter(f"{name} must be an int >= 0, got {value!r}")
    if not 0 <= value <= LARGEST_COUNT:
        raise InvalidParameter(f"{name} must be an int from 0 to {LARGEST_COUNT}, got {value!r}")
    return int(value)


def random_seed(value: object) -> int | None:
    """Return a random seed after checking it is None or an int >= 0 (what numpy's
    ``default_rng`` takes)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise InvalidParameter(f"seed must be an int >= 0 or None, got {value!r}")
    return int(value)


def priority(value: int) -> int:
    """Return a task priority after checking it is an int >= 0."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise InvalidParameter(f"priority must be an int >= 0, got {value!r}")
    return int(value)


def check_frame(frame: object, kind: object) -> None:
    """Check a frame argument: a name (str) and its kind, "body", "site" or "geom"."""
    if not isinstance(frame, str):
        raise InvalidParameter(f"frame must be a frame name (str), got {frame!r}")
    if kind not in ("body", "site", "geom"):
        raise InvalidParameter(f"kind must be 'body', 'site' or 'geom', got {kind!r}")
