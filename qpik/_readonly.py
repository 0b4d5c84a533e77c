"""Read-only arrays that stay read-only."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def read_only(value: npt.ArrayLike) -> np.ndarray:
    """A read-only copy of ``value`` whose ``writeable`` flag cannot be set back to True: its
    memory is an immutable ``bytes`` object, so ``array.flags.writeable = True`` and any write
    into it raise ``ValueError``. (An array that owns its memory may be made writeable again.)"""
    array = np.asarray(value)
    return np.frombuffer(array.tobytes(), dtype=array.dtype).reshape(array.shape)
