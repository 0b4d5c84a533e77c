"""JointVelocityLimit: cap the speed of hinge and slide joints."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np

from .._validate import positive
from ..configuration import Configuration
from ..exceptions import InvalidParameter, MissingLimits
from .limit import Bounds, Limit, compact_index, joint_index, scalar_joints

CUSTOM_PREFIX = "max_velocity:"
"""A model carries a joint's speed limit [rad/s, m/s] as ``<numeric name="max_velocity:JOINT">``."""


class JointVelocityLimit(Limit):
    r"""Bound each hinge and slide joint's step by its speed: :math:`|\Delta q| \le v_{max}\,dt`.

    Args:
        model: The MuJoCo model.
        max_velocity: [rad/s or m/s]: a scalar for every hinge and slide joint, a mapping from
            joint name to limit for some of them, or None to use the limits the model carries
            as ``<custom><numeric name="max_velocity:JOINT" data="..."/></custom>``.

    Raises:
        MissingLimits: if ``max_velocity`` is None and the model carries no velocity limits.
        InvalidJoint: if a mapping names a joint that is not a hinge or slide joint of the model.
        InvalidParameter: if a limit is negative or not a number.
    """

    scenario_type = "joint_velocity"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"max_velocity": (float, dict)}

    def __init__(
        self, model: mujoco.MjModel, max_velocity: float | Mapping[str, float] | None = None
    ) -> None:
        super().__init__(model)
        if max_velocity is None:
            limits = _model_velocity_limits(model)
        elif isinstance(max_velocity, Mapping):
            limits = {
                joint_index(model, name): positive(v, f"max_velocity[{name!r}]", allow_zero=True)
                for name, v in max_velocity.items()
            }
        elif isinstance(max_velocity, int | float) and not isinstance(max_velocity, bool):
            v = positive(max_velocity, "max_velocity", allow_zero=True)
            limits = dict.fromkeys(scalar_joints(model), v)
        else:
            raise InvalidParameter(
                f"max_velocity must be a number, a mapping of joint names to numbers, or None; "
                f"got {max_velocity!r}"
            )
        self.joints = np.array(sorted(limits), dtype=int)
        self._max_velocity = np.array([limits[j] for j in self.joints])
        self._max_velocity.flags.writeable = False
        self.dofs = model.jnt_dofadr[self.joints]
        self._dofs = compact_index(self.dofs)
        self._bounds: tuple[float, Bounds] | None = None

    @property
    def max_velocity(self) -> np.ndarray:
        """Speed limits [rad/s or m/s] of ``joints``, read-only: make a new limit to change them."""
        return self._max_velocity

    def bounds(self, config: Configuration, dt: float) -> Bounds:
        if self._bounds is None or self._bounds[0] != dt:
            upper = self.max_velocity * dt
            lower = -upper
            upper.flags.writeable = lower.flags.writeable = False
            self._bounds = (dt, Bounds(self._dofs, lower, upper))
        return self._bounds[1]

    def speed_violation(self, dq: np.ndarray, dt: float) -> float:
        """How far a step ``dq`` ``(nv,)`` over ``dt`` [s] passes ``v_max dt`` [rad, m], or 0."""
        return float(np.max(np.abs(dq[self.dofs]) - self.max_velocity * dt, initial=0.0))

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        """``speed/lim``: the largest joint speed of the step ``dq`` ``(nv,)`` over ``dt`` [s]
        relative to its limit (1 at the limit, above 1 broken; infinite for a motion against a
        zero limit)."""
        moved = np.abs(dq[self.dofs])
        allowed = self.max_velocity * dt
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(allowed > 0, moved / allowed, np.where(moved > 0, np.inf, 0.0))
        return {"speed/lim": float(ratios.max(initial=0.0))}


def _model_velocity_limits(model: mujoco.MjModel) -> dict[int, float]:
    limits = {}
    for i in range(model.nnumeric):
        name = model.numeric(i).name
        if name.startswith(CUSTOM_PREFIX):
            joint = joint_index(model, name.removeprefix(CUSTOM_PREFIX))
            limits[joint] = positive(float(model.numeric(i).data[0]), name, allow_zero=True)
    if not limits:
        raise MissingLimits(
            "the model carries no velocity limits (custom numeric 'max_velocity:JOINT'); "
            "pass max_velocity as a number or a mapping of joint names to numbers"
        )
    return limits
