"""Base class of limits that bound each degree of freedom of a step."""

from __future__ import annotations

import abc
from typing import NamedTuple

import mujoco
import numpy as np

from ..configuration import Configuration
from ..exceptions import InvalidJoint


class Bounds(NamedTuple):
    r"""Box :math:`lower \le \Delta q_{dofs} \le upper` on some degrees of freedom.

    Attributes:
        dofs: Indices into the tangent space ``(n,)``.
        lower: ``(n,)``, each <= 0 so that :math:`\Delta q = 0` is always allowed.
        upper: ``(n,)``, each >= 0.
    """

    dofs: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class Limit(abc.ABC):
    """A limit that bounds the step of some degrees of freedom."""

    @abc.abstractmethod
    def bounds(self, config: Configuration, dt: float) -> Bounds:
        """Bounds on the step from ``config`` over a timestep ``dt`` [s]."""


def scalar_joints(model: mujoco.MjModel) -> list[int]:
    """Indices of the hinge and slide joints, in model order."""
    scalar = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    return [j for j in range(model.njnt) if int(model.jnt_type[j]) in scalar]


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
