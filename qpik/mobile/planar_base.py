"""The joints of a planar mobile base: slides along world x and y, then a hinge about world z."""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from ..exceptions import InvalidJoint
from ..joints import joint_index


class PlanarBaseJoints(NamedTuple):
    """Where a planar base's joints ``x``, ``y``, ``yaw`` live, in that order.

    Attributes:
        joints: Joint indices ``(3,)``.
        dofs: Their indices in the tangent space ``(3,)``.
        qpos: Their indices in the configuration ``(3,)``.
    """

    joints: np.ndarray
    dofs: np.ndarray
    qpos: np.ndarray


def planar_base_joints(model: mujoco.MjModel, x: str, y: str, yaw: str) -> PlanarBaseJoints:
    """Look up and check the base's joints: ``x``, ``y`` slides along the world x and y axes,
    ``yaw`` a hinge about the world z axis, at the top of the kinematic tree with the slides
    above the hinge (so the slides never turn and ``yaw`` is the base's heading).

    Raises:
        InvalidJoint: if a joint is missing or of the wrong type (listing the model's joints of
            the right type), along the wrong axis, or not at the top of the tree.
    """
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    names = (x, y, yaw)
    joints = [
        _joint(model, name, kind) for name, kind in zip(names, (slide, slide, hinge), strict=True)
    ]
    dofs = [int(model.jnt_dofadr[j]) for j in joints]
    for dof, allowed in ((dofs[0], {dofs[1]}), (dofs[1], {dofs[0]}), (dofs[2], set(dofs[:2]))):
        above = set()
        parent = int(model.dof_parentid[dof])
        while parent >= 0:
            above.add(parent)
            parent = int(model.dof_parentid[parent])
        if not above <= allowed or (dof == dofs[2] and above != allowed):
            raise InvalidJoint(
                f"a planar base needs {x!r} and {y!r} above {yaw!r} at the top of the kinematic "
                f"tree, with no other joint above them"
            )
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    for name, joint, axis in zip(names, joints, np.eye(3), strict=True):
        if not np.allclose(data.xaxis[joint], axis, atol=1e-9):
            raise InvalidJoint(
                f"a planar base needs {name!r} along the world axis {axis.tolist()}, "
                f"got {data.xaxis[joint].round(6).tolist()}"
            )
    indices = np.array(joints, dtype=int)
    return PlanarBaseJoints(indices, model.jnt_dofadr[indices], model.jnt_qposadr[indices])


def _joint(model: mujoco.MjModel, name: str, kind: mujoco.mjtJoint) -> int:
    joint = joint_index(model, name)
    if int(model.jnt_type[joint]) != int(kind):
        wanted = "slide" if kind == mujoco.mjtJoint.mjJNT_SLIDE else "hinge"
        valid = [model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == kind]
        names = ", ".join(repr(n) for n in valid) or "none"
        raise InvalidJoint(
            f"a planar base needs {name!r} to be a {wanted} joint; "
            f"the model's {wanted} joints are: {names}"
        )
    return joint
