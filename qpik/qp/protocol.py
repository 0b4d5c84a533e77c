"""Protocol checks: what a custom task or limit returns, checked before any backend sees it.

The built-in tasks and limits (classes defined in qpik itself) are trusted and not checked; a
subclass defined elsewhere, even of a built-in, is.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np

from ..exceptions import InvalidParameter, InvalidShape, NonFiniteValue
from ..limits.limit import Bounds, Equality, Inequality
from ..tasks.task import Residual


def trusted(item: object) -> bool:
    """Whether ``item``'s class is one of qpik's own, whose outputs need no checks."""
    cls = type(item)
    known = _TRUSTED.get(cls)
    if known is None:
        known = _TRUSTED[cls] = cls.__module__.split(".")[0] == "qpik"
    return known


def checked_residual(name: str, residual: object, nv: int) -> Residual:
    """``residual`` if it is a :class:`Residual` of finite arrays, ``jacobian`` ``(k, nv)``,
    ``target`` ``(k,)`` and ``error`` 1-D; else :class:`InvalidShape` or
    :class:`NonFiniteValue` naming the task ``name``."""
    if not isinstance(residual, Residual):
        raise InvalidShape(f"task {name}'s residual must be a Residual, got {residual!r}")
    jacobian, target, error = (_array(name, part) for part in residual)
    rows = jacobian.shape[0] if jacobian.ndim == 2 else -1
    if jacobian.shape != (rows, nv) or target.shape != (rows,) or error.ndim != 1:
        raise InvalidShape(
            f"task {name} must give a jacobian (k, {nv}), a target (k,) and a 1-D error; got "
            f"shapes {jacobian.shape}, {target.shape} and {error.shape}"
        )
    _finite(name, "residual", jacobian, target, error)
    return Residual(jacobian, target, error)


def checked_bounds(
    name: str, box: object, nv: int, meets: tuple[np.ndarray, np.ndarray] | None = None
) -> Bounds | None:
    """``box`` if it is None or :class:`Bounds` with valid ``dofs`` and ``lower <= 0 <= upper``
    of their size (infinite allowed, NaN not), or for yielding bounds (``meets``, the other
    limits' box ``(nv,)`` each) ``lower <= upper`` meeting that box; else a :class:`QpikError`
    naming the limit."""
    if box is None:
        return None
    if not isinstance(box, Bounds):
        raise InvalidShape(f"limit {name}'s bounds must be Bounds or None, got {box!r}")
    try:
        dofs = np.arange(nv)[box.dofs]
    except (IndexError, TypeError, ValueError) as error:
        raise InvalidShape(
            f"limit {name}'s bounds name degrees of freedom {box.dofs!r}; valid are 0 to {nv - 1}"
        ) from error
    lower, upper = _array(name, box.lower), _array(name, box.upper)
    if dofs.ndim != 1 or lower.shape != dofs.shape or upper.shape != dofs.shape:
        raise InvalidShape(
            f"limit {name}'s bounds must give lower and upper of the size of dofs "
            f"{dofs.shape}, got {lower.shape} and {upper.shape}"
        )
    if np.isnan(lower).any() or np.isnan(upper).any():
        raise NonFiniteValue(f"limit {name}'s bounds hold NaN: lower {lower}, upper {upper}")
    if meets is not None:
        others_lower, others_upper = meets[0][box.dofs], meets[1][box.dofs]
        if (np.maximum(lower, others_lower) > np.minimum(upper, others_upper)).any():
            raise NonFiniteValue(
                f"limit {name}'s yielding bounds must meet the other limits' box "
                f"[{others_lower}, {others_upper}], got lower {lower} and upper {upper}"
            )
    elif (lower > 0.0).any() or (upper < 0.0).any():
        raise NonFiniteValue(
            f"limit {name}'s bounds must allow no motion (lower <= 0 <= upper), got lower "
            f"{lower} and upper {upper}"
        )
    return Bounds(box.dofs, lower, upper)


def checked_rows(name: str, rows: object, nv: int, kind: type[_Rows]) -> _Rows | None:
    """``rows`` if None or a ``kind`` (:class:`Equality` or :class:`Inequality`) with a finite
    matrix ``(k, nv)``, a finite vector ``(k,)`` (each >= 0 for inequality rows, so that no
    motion stays allowed, or >= ``-restoring`` where the rows declare it) and ``k`` labels if
    any; else a :class:`QpikError` naming the limit."""
    if rows is None:
        return None
    label = kind.__name__.lower()
    if not isinstance(rows, kind):
        raise InvalidShape(
            f"limit {name}'s {label} must be a {kind.__name__} or None, got {rows!r}"
        )
    matrix, vector = _array(name, rows.matrix), _array(name, rows.vector)
    count = vector.shape[0] if vector.ndim == 1 else -1
    labels = rows.labels
    if matrix.shape != (count, nv) or (labels is not None and len(labels) != count):
        raise InvalidShape(
            f"limit {name}'s {label} rows must be a matrix (k, {nv}) and a vector (k,) (and k "
            f"labels), got shapes {matrix.shape} and {vector.shape}"
        )
    _finite(name, f"{label} rows", matrix, vector)
    if not isinstance(rows, Inequality):
        return kind(matrix, vector, labels)
    restoring = _restoring(name, rows.restoring, count)
    if (vector < -restoring).any():
        raise NonFiniteValue(
            f"limit {name}'s inequality vector must be >= 0 (no motion allowed), or >= "
            f"-restoring {-restoring} on restoring rows, got {vector}"
        )
    return kind(matrix, vector, labels, None if rows.restoring is None else restoring)


_TRUSTED: dict[type, bool] = {}
_Rows = TypeVar("_Rows", Equality, Inequality)


def _array(name: str, value: object) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidShape(f"{name} returned a non-numeric array: {value!r}") from error


def _restoring(name: str, restoring: object, count: int) -> np.ndarray:
    """An inequality's ``restoring`` as ``(count,)``, each finite and >= 0 (0 for None)."""
    if restoring is None:
        return np.zeros(count)
    values = _array(name, restoring)
    if values.shape not in ((), (count,)):
        raise InvalidShape(
            f"limit {name}'s restoring must be a number or one per row ({count},), got shape "
            f"{values.shape}"
        )
    _finite(name, "restoring", values)
    if (values < 0.0).any():
        raise InvalidParameter(f"limit {name}'s restoring must be >= 0, got {values}")
    return np.broadcast_to(values, (count,)).copy()


def _finite(name: str, what: str, *arrays: np.ndarray) -> None:
    if not all(np.isfinite(array).all() for array in arrays):
        raise NonFiniteValue(f"{name}'s {what} must be finite, got NaN or infinity")
