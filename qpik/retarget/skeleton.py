"""A kinematic tree of rigid bones, its forward kinematics, and the turn from a Y-up world to
qpik's Z-up one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import quaternion

Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""``C``: +90° about x, taking a Y-up world (x forward, y up, z right) to a Z-up one (x forward,
y left, z up): ``(x, y, z) ↦ (x, −z, y)``."""


@dataclass(frozen=True)
class Skeleton:
    """Joints in topological order, each with its parent and its fixed offset.

    Attributes:
        names: The ``K`` joint (body) names; ``names[0]`` is the root.
        parents: ``parents[k] < k`` is the parent of joint ``k``; ``parents[0] == -1``.
        offsets: ``(K, 3)`` position of each joint in its parent's frame, in [m] (the root's
            row is unused).
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray

    def forward(
        self,
        root_position: np.ndarray,
        local_quat: np.ndarray,
        translations: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """World positions ``(T, K, 3)`` and orientations ``(T, K, 4)`` ``[w, x, y, z]``.

        ``local_quat (T, K, 4)`` holds each joint's rotation in its parent's frame (the root's
        in the world); with ``R_k = R_parent(k) · r_k`` and ``p_k = p_parent(k) +
        R_parent(k) · t_k``, the root at ``root_position (T, 3)``, where ``t_k`` is the offset,
        or ``translations[:, k]`` ``(T, K, 3)`` where given (joints that translate).
        """
        local = quaternion.to_matrix(local_quat)
        frames = local.shape[0]
        count = len(self.names)
        moved = np.broadcast_to(self.offsets, (frames, count, 3))
        if translations is not None:
            moved = translations
        positions = np.empty((frames, count, 3))
        rotations = np.empty((frames, count, 3, 3))
        positions[:, 0] = root_position
        rotations[:, 0] = local[:, 0]
        for k in range(1, count):
            parent = self.parents[k]
            step = np.einsum("tij,tj->ti", rotations[:, parent], moved[:, k])
            positions[:, k] = positions[:, parent] + step
            rotations[:, k] = rotations[:, parent] @ local[:, k]
        return positions, quaternion.from_matrix(rotations)


def y_up_to_z_up(positions: np.ndarray, orientations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions and orientations of a Y-up source in the Z-up world: ``p' = C p`` and
    ``R' = C R Cᵀ``, so each body frame turns with the world (a source's rest pose, identity in
    its own world, stays identity) and axes keep their meaning (x forward, z up)."""
    turn = quaternion.from_matrix(Y_UP_TO_Z_UP)
    inverse = turn * np.array([1.0, -1.0, -1.0, -1.0])
    turned = quaternion.multiply(quaternion.multiply(turn, orientations), inverse)
    return positions @ Y_UP_TO_Z_UP.T, turned
