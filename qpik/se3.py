"""The few SO(3)/SE(3) operations qpik needs, on MuJoCo's ``mju_*`` functions where possible."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from ._native import core
from ._util.readonly import read_only
from ._util.validate import LARGEST, finite_array
from .exceptions import InvalidParameter, InvalidTarget

ORTHONORMAL_TOLERANCE = 1e-6


def transform(value: npt.ArrayLike, name: str = "transform") -> np.ndarray:
    """Return a validated copy of a 4x4 homogeneous transform.

    Raises:
        InvalidShape: if it is not 4x4.
        NonFiniteValue: if it holds NaN or infinity.
        InvalidTarget: if its last row is not ``[0, 0, 0, 1]`` or its rotation block is not a
            proper rotation (orthonormal to 1e-6, determinant +1).
    """
    matrix = finite_array(value, name, (4, 4))
    rows = matrix.tolist()
    if rows[3] != [0.0, 0.0, 0.0, 1.0]:
        raise InvalidTarget(f"{name} must have last row [0, 0, 0, 1], got {matrix[3]}")
    determinant, gram = _rotation_test(rows[0][:3], rows[1][:3], rows[2][:3])
    if determinant <= 0.0 or max(map(abs, gram)) > ORTHONORMAL_TOLERANCE:
        raise InvalidTarget(
            f"the rotation block of {name} must be a rotation matrix (orthonormal to "
            f"{ORTHONORMAL_TOLERANCE:g}, det +1), got {matrix[:3, :3]}"
        )
    return matrix


def _rotation_test(first: Any, second: Any, third: Any) -> tuple[Any, tuple[Any, ...]]:
    """The determinant of a 3x3 block given by its rows, and its Gram matrix's departure from
    the identity (the columns' squared norms minus 1, then their dot products: all ~0 for a
    rotation); on floats, or elementwise on arrays of blocks' entries."""
    (a, b, c), (d, e, f), (g, h, i) = first, second, third
    determinant = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    gram = (
        a * a + d * d + g * g - 1.0,
        b * b + e * e + h * h - 1.0,
        c * c + f * f + i * i - 1.0,
        a * b + d * e + g * h,
        a * c + d * f + g * i,
        b * c + e * f + h * i,
    )
    return determinant, gram


def pose(
    position: npt.ArrayLike,
    quaternion: npt.ArrayLike | None = None,
    rotation: npt.ArrayLike | None = None,
) -> np.ndarray:
    """A 4x4 homogeneous transform from a position and an orientation, e.g. a pose target.

    Args:
        position: Translation ``(3,)`` [m].
        quaternion: Orientation ``[w, x, y, z]`` (MuJoCo's order), normalised here; it must be
            non-zero.
        rotation: Orientation as a rotation matrix ``(3, 3)``, instead of ``quaternion``.

    Returns:
        The transform ``(4, 4)``; the identity rotation when neither orientation is given.

    Raises:
        InvalidParameter: if both ``quaternion`` and ``rotation`` are given.
        InvalidShape: if an argument has the wrong shape.
        NonFiniteValue: if an argument holds NaN or infinity.
        InvalidTarget: if the quaternion is zero or ``rotation`` is not a proper rotation
            (orthonormal to 1e-6, determinant +1).
    """
    if quaternion is not None and rotation is not None:
        raise InvalidParameter("give the orientation as quaternion or as rotation, not both")
    matrix = np.eye(4)
    matrix[:3, 3] = finite_array(position, "position", (3,))
    if quaternion is not None:
        matrix[:3, :3] = quaternion_to_rotation(quaternion)
    elif rotation is not None:
        matrix[:3, :3] = finite_array(rotation, "rotation", (3, 3))
        transform(matrix, "pose(rotation=...)")
    return matrix


def are_transforms(values: np.ndarray) -> bool:
    """Whether a float array ``(T, 4, 4)`` holds ``T`` transforms that :func:`transform` accepts,
    by its checks in its order of operations, on all at once."""
    if values.ndim != 3 or values.shape[1:] != (4, 4):
        return False
    if len(values) == 0:
        return True
    if not np.abs(values).max() <= LARGEST:  # also False for NaN
        return False
    if not (values[:, 3] == [0.0, 0.0, 0.0, 1.0]).all():
        return False
    determinant, gram = _rotation_test(*np.moveaxis(values[:, :3, :3], (0, 1), (-1, 0)))
    return bool((determinant > 0.0).all() and np.abs(gram).max() <= ORTHONORMAL_TOLERANCE)


def read_only_transform(value: npt.ArrayLike, name: str = "transform") -> np.ndarray:
    """:func:`transform`, as a :func:`~qpik._util.readonly.read_only` copy, checked and copied
    in the compiled core for a float64 4x4 C-ordered numpy array (the same checks); anything
    else, and any pose the core rejects, goes to :func:`transform`, which raises."""
    if core is not None:
        checked: np.ndarray | None = core.pose_target(value)
        if checked is not None:
            return checked
    return read_only(transform(value, name))


def quaternion_to_rotation(quat: npt.ArrayLike, name: str = "quaternion") -> np.ndarray:
    """Rotation matrix of a quaternion ``[w, x, y, z]`` (MuJoCo's order); it is normalised first."""
    q = finite_array(quat, name, (4,))
    norm = np.linalg.norm(q)
    if norm < 1e-9:
        raise InvalidTarget(f"{name} must be non-zero, got {q}")
    matrix = np.empty(9)
    mujoco.mju_quat2Mat(matrix, q / norm)
    return matrix.reshape(3, 3)


def log_rotation(matrix: np.ndarray) -> np.ndarray:
    r"""Rotation vector :math:`\phi` of :math:`R = \exp([\phi]_\times)`, with norm at most pi."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(matrix).reshape(9))
    phi = np.empty(3)
    mujoco.mju_quat2Vel(phi, quat, 1.0)
    return phi


def orientation_error(rotation_target: np.ndarray, rotation_current: np.ndarray) -> np.ndarray:
    r"""World-frame orientation error :math:`\log(R_{target} R_{current}^\top)`."""
    return log_rotation(rotation_target @ rotation_current.T)


def skew(v: np.ndarray) -> np.ndarray:
    r"""The matrix :math:`[v]_\times` with :math:`[v]_\times w = v \times w`."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def right_jacobian_inverse(phi: np.ndarray) -> np.ndarray:
    r"""Inverse right Jacobian of SO(3).

    It gives :math:`\log(\exp(\phi)\exp(x)) \approx \phi + J_r^{-1}(\phi)\,x` for small :math:`x`:

    .. math::

        J_r^{-1}(\phi) = I + \tfrac12 [\phi]_\times
            + \left(\frac{1}{\theta^2} - \frac{\cot(\theta/2)}{2\theta}\right) [\phi]_\times^2,
        \qquad \theta = \|\phi\|,

    with the coefficient's series :math:`1/12 + \theta^2/720` near :math:`\theta = 0`.
    """
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    squared = x * x + y * y + z * z
    theta = math.sqrt(squared)
    if theta < 1e-4:
        coefficient = 1.0 / 12.0 + squared / 720.0
    else:
        coefficient = 1.0 / squared - 1.0 / (2.0 * theta * math.tan(0.5 * theta))
    # [phi]x^2 = phi phi^T - |phi|^2 I
    diagonal = 1.0 - coefficient * squared
    xy, xz, yz = coefficient * x * y, coefficient * x * z, coefficient * y * z
    return np.array(
        [
            *(diagonal + coefficient * x * x, xy - 0.5 * z, xz + 0.5 * y),
            *(xy + 0.5 * z, diagonal + coefficient * y * y, yz - 0.5 * x),
            *(xz - 0.5 * y, yz + 0.5 * x, diagonal + coefficient * z * z),
        ]
    ).reshape(3, 3)
