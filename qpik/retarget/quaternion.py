"""Unit quaternions ``[w, x, y, z]`` (MuJoCo's order) over arrays of any leading shape."""

from __future__ import annotations

import numpy as np

_LERP_ABOVE = 1.0 - 1e-9
"""Where ``|q0 · q1|`` exceeds this, the angle is too small for the slerp quotient: lerp."""


def to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    w, x, y, z = np.moveaxis(quat, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` with ``w ≥ 0`` of rotation matrices ``(..., 3, 3)``, by
    Shepperd's method: the largest of ``4w², 4x², 4y², 4z²`` (from the trace and the diagonal)
    is the pivot, the other components follow from the off-diagonal sums and differences."""
    m = np.asarray(matrix, dtype=float)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    squares = np.stack(
        [1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1
    )
    pivot = np.argmax(squares, axis=-1)
    d21, d02, d10 = (
        m[..., 2, 1] - m[..., 1, 2],
        m[..., 0, 2] - m[..., 2, 0],
        m[..., 1, 0] - m[..., 0, 1],
    )
    s10, s02, s21 = (
        m[..., 1, 0] + m[..., 0, 1],
        m[..., 0, 2] + m[..., 2, 0],
        m[..., 2, 1] + m[..., 1, 2],
    )
    rows = np.stack(
        [
            np.stack([squares[..., 0], d21, d02, d10], -1),
            np.stack([d21, squares[..., 1], s10, s02], -1),
            np.stack([d02, s10, squares[..., 2], s21], -1),
            np.stack([d10, s02, s21, squares[..., 3]], -1),
        ],
        -2,
    )
    quat = np.take_along_axis(rows, pivot[..., None, None], axis=-2)[..., 0, :]
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    return np.where(quat[..., :1] < 0, -quat, quat)


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products ``a ⊗ b`` (the rotation ``b`` first, then ``a``)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation from ``q0`` (``t = 0``) to ``q1`` (``t = 1``) on the shorter arc:
    ``(sin((1 − t)θ) q0 + sin(tθ) q1) / sin θ`` with ``cos θ = |q0 · q1|``; ``t`` broadcasts
    against the leading shape."""
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.minimum(np.abs(dot), 1.0)
    t = np.asarray(t, dtype=float)[..., None]
    theta = np.arccos(dot)
    near = dot > _LERP_ABOVE
    sin_theta = np.where(near, 1.0, np.sin(theta))
    w0 = np.where(near, 1 - t, np.sin((1 - t) * theta) / sin_theta)
    w1 = np.where(near, t, np.sin(t * theta) / sin_theta)
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def about_axis(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """``[cos(θ/2), sin(θ/2) a]``: turns by ``angle (...)`` [rad] about the unit ``axis (3,)``."""
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)
