"""A robot's shoulders of three hinges, and the source's arm rotation as their angles."""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from .metrics import ARM


class Shoulder(NamedTuple):
    """A body turned by three hinges on orthogonal axes, all of its joints.

    Attributes:
        body: The arm's body.
        parent: The body it hangs from.
        qpos: ``(3,)`` the hinges' addresses in ``qpos``, in the model's order.
        dofs: ``(3,)`` their degrees of freedom.
        axes: ``(3, 3)`` their axes in the body's frame, one a row.
        rest: ``(3, 3)`` the body's rotation in its parent's frame at zero angles.
        low, high: ``(3,)`` their ranges [rad].
    """

    body: str
    parent: str
    qpos: np.ndarray
    dofs: np.ndarray
    axes: np.ndarray
    rest: np.ndarray
    low: np.ndarray
    high: np.ndarray


def shoulders(model: mujoco.MjModel) -> list[Shoulder]:
    """The topmost bodies named like a shoulder or upper arm whose joints are three hinges on
    orthogonal axes."""
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    found = []
    for body in range(1, model.nbody):
        parent = int(model.body_parentid[body])
        if not ARM.search(model.body(body).name) or ARM.search(model.body(parent).name):
            continue
        first, number = int(model.body_jntadr[body]), int(model.body_jntnum[body])
        joints = np.arange(first, first + number)
        if number != 3 or any(model.jnt_type[j] != hinge for j in joints):
            continue
        axes = model.jnt_axis[joints] / np.linalg.norm(model.jnt_axis[joints], axis=1)[:, None]
        if not np.allclose(axes @ axes.T, np.eye(3), atol=1e-9):
            continue
        rest = np.empty(9)
        mujoco.mju_quat2Mat(rest, model.body_quat[body])
        found.append(
            Shoulder(
                model.body(body).name,
                model.body(parent).name,
                model.jnt_qposadr[joints].copy(),
                model.jnt_dofadr[joints].copy(),
                axes,
                rest.reshape(3, 3),
                model.jnt_range[joints, 0].copy(),
                model.jnt_range[joints, 1].copy(),
            )
        )
    return found


def near_angles(shoulder: Shoulder, rotations: np.ndarray) -> np.ndarray:
    r"""The hinge angles ``(T, 3)`` [rad] that turn ``shoulder``'s body to ``rotations``
    ``(T, 3, 3)`` in its parent's frame, on the branch nearer the rest pose.

    With the axes :math:`a, b, c` and :math:`s = \det [a\ b\ c]`, the frame
    :math:`M = [a\ b\ s c]` turns :math:`R_a(\theta_1) R_b(\theta_2) R_c(\theta_3) =
    R_0^\top R` into :math:`M^\top R_0^\top R M = R_x(\theta_1) R_y(\theta_2)
    R_z(s \theta_3)`, whose angles are :math:`\theta_2 = \arcsin m_{02}`,
    :math:`\theta_1 = \operatorname{atan2}(-m_{12}, m_{22})`,
    :math:`s \theta_3 = \operatorname{atan2}(-m_{01}, m_{00})`. Every rotation is also
    :math:`(\theta_1 \pm \pi, \pi - \theta_2, \theta_3 \pm \pi)`; this is the one with
    :math:`|\theta_2| \le \pi / 2`. Angles outside the hinges' ranges are not clipped.
    """
    a, b, c = shoulder.axes
    sign = float(np.sign(np.linalg.det(shoulder.axes)))
    frame = np.column_stack([a, b, sign * c])
    m = frame.T @ shoulder.rest.T @ rotations @ frame
    angles = np.empty((len(rotations), 3))
    angles[:, 1] = np.arcsin(np.clip(m[:, 0, 2], -1.0, 1.0))
    angles[:, 0] = np.arctan2(-m[:, 1, 2], m[:, 2, 2])
    angles[:, 2] = sign * np.arctan2(-m[:, 0, 1], m[:, 0, 0])
    return angles
