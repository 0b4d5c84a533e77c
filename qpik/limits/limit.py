"""Base class of limits: bounds on degrees of freedom, and linear rows on the whole step."""

from __future__ import annotations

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


class Equality(NamedTuple):
    r"""Rows :math:`M \Delta q = v` that every step must satisfy exactly.

    Attributes:
        matrix: :math:`M` ``(k, nv)``.
        vector: :math:`v` ``(k,)``.
    """

    matrix: np.ndarray
    vector: np.ndarray


class Inequality(NamedTuple):
    r"""Rows :math:`M \Delta q \le v` that every step must satisfy.

    Attributes:
        matrix: :math:`M` ``(k, nv)``.
        vector: :math:`v` ``(k,)``, each >= 0 so that :math:`\Delta q = 0` is always allowed.
    """

    matrix: np.ndarray
    vector: np.ndarray


class Limit:
    """A constraint on the step: bounds on some degrees of freedom, equality rows, inequality rows.

    A limit implements the kinds it contributes; each of the others gives None, and adds nothing
    to the QP.
    """

    def bounds(self, config: Configuration, dt: float) -> Bounds | None:
        """Bounds on the step from ``config`` over a timestep ``dt`` [s], or None."""
        return None

    def equality(self, config: Configuration, dt: float) -> Equality | None:
        """Equality rows on the step from ``config`` over a timestep ``dt`` [s], or None."""
        return None

    def inequality(self, config: Configuration, dt: float) -> Inequality | None:
        """Inequality rows on the step from ``config`` over a timestep ``dt`` [s], or None."""
        return None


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
