"""Joints by name and type: the index helpers that limits, tasks and mobile bases share."""

from __future__ import annotations

import mujoco
import numpy as np

from .exceptions import InvalidJoint


def compact_index(indices: np.ndarray) -> np.ndarray | slice:
    """The slice equal to ``indices`` where they are consecutive (cheaper to index), else them."""
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


def scalar_joints(model: mujoco.MjModel) -> list[int]:
    """Indices of the hinge and slide joints, in model order."""
    scalar = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    return [j for j in range(model.njnt) if int(model.jnt_type[j]) in scalar]


def any_joint_index(model: mujoco.MjModel, name: str) -> int:
    """Index of the joint ``name`` of any type, with an error that lists the valid names."""
    index = (
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) if isinstance(name, str) else -1
    )
    if index < 0:
        names = ", ".join(repr(model.joint(j).name) for j in range(model.njnt)) or "none"
        raise InvalidJoint(f"no joint named {name!r}; the model's are: {names}")
    return int(index)


def joint_index(model: mujoco.MjModel, name: str) -> int:
    """Index of the hinge or slide joint ``name``, with an error that lists the valid names."""
    index = (
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) if isinstance(name, str) else -1
    )
    valid = scalar_joints(model)
    if index not in valid:
        names = ", ".join(repr(model.joint(j).name) for j in valid) or "none"
        raise InvalidJoint(f"no hinge or slide joint named {name!r}; the model's are: {names}")
    return int(index)
