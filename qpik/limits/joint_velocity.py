"""JointVelocityLimit: cap the speed of joints, hinge and slide, ball and free."""

from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import mujoco
import numpy as np

from .._util.readonly import read_only
from .._util.validate import positive
from ..configuration import Configuration
from ..exceptions import InvalidParameter, MissingLimits
from ..joints import any_joint_index, compact_index, scalar_joints
from ..kernels import Example, KernelValue, compiled_kernel
from .limit import Bounds, Limit

CUSTOM_PREFIX = "max_velocity:"
"""A model carries a joint's speed limit as ``<numeric name="max_velocity:JOINT" data="...">``:
one value [rad/s or m/s] for a hinge, slide or ball joint, two (linear [m/s], angular [rad/s])
for a free joint."""

Speed = float | Sequence[float]
"""One joint's limit: a number, or ``(linear, angular)`` for a free joint."""


@compiled_kernel("joint_velocity", example=Example("panda", {"max_velocity": 1.0}))
class JointVelocityLimit(Limit):
    r"""Bound each degree of freedom's step by its speed: :math:`|\Delta q_i| \le v_i\,dt`.

    A hinge or slide joint has one degree of freedom and one limit [rad/s or m/s]. A ball joint
    has three angular ones and takes one limit [rad/s] for all three. A free joint takes
    ``(linear [m/s], angular [rad/s])``: the first bounds each of its three world-axis
    translation rates, the second each of its three rotation rates (MuJoCo's tangent of a free
    joint: world-frame linear, then body-frame angular velocity). The bounds are per axis (a
    box), so a free joint's speed along a diagonal may reach :math:`\sqrt{3}` times the limit.

    Args:
        model: The MuJoCo model.
        max_velocity: A scalar [rad/s or m/s] for every hinge and slide joint (ball and free
            joints are left unbounded: a scalar cannot hold both a linear and an angular
            limit); a mapping from joint name to limit (a number, or a pair for a free joint)
            for some joints of any type; or None to use the limits the model carries as
            ``<custom><numeric name="max_velocity:JOINT" data="..."/></custom>``.

    Raises:
        MissingLimits: if ``max_velocity`` is None and the model carries no velocity limits.
        InvalidJoint: if a mapping or the model names a joint the model does not have.
        InvalidParameter: if a limit is negative, not a number, or not a pair for a free joint.
    """

    scenario_type = "joint_velocity"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"max_velocity": (float, dict)}

    def __init__(
        self, model: mujoco.MjModel, max_velocity: float | Mapping[str, Speed] | None = None
    ) -> None:
        super().__init__(model)
        if max_velocity is None:
            limits = _model_velocity_limits(model)
        elif isinstance(max_velocity, Mapping):
            limits = {}
            for name, speed in max_velocity.items():
                joint = any_joint_index(model, name)
                limits[joint] = joint_dof_limits(model, joint, speed, f"max_velocity[{name!r}]")
        elif is_number(max_velocity):
            v = positive(max_velocity, "max_velocity", allow_zero=True)
            limits = {joint: [v] for joint in scalar_joints(model)}
        else:
            raise InvalidParameter(
                f"max_velocity must be a number, a mapping of joint names to numbers (a pair "
                f"(linear, angular) for a free joint), or None; got {max_velocity!r}"
            )
        joints = sorted(limits)
        dofs = [model.jnt_dofadr[j] + np.arange(len(limits[j])) for j in joints]
        self._joints = read_only(np.array(joints, dtype=int))
        self._dof_indices = read_only(np.concatenate(dofs) if dofs else np.zeros(0, dtype=int))
        self._max_velocity = read_only(
            np.array([v for j in joints for v in limits[j]], dtype=float)
        )
        self._dofs = compact_index(self.dofs)
        self._bounds: tuple[float, Bounds] | None = None

    @property
    def joints(self) -> np.ndarray:
        """The joints bounded, in model order, read-only."""
        return self._joints

    @property
    def dofs(self) -> np.ndarray:
        """The degrees of freedom bounded, read-only: make a new limit to change them."""
        return self._dof_indices

    @property
    def max_velocity(self) -> np.ndarray:
        """Speed limits [rad/s or m/s] of the degrees of freedom ``dofs``, read-only: make a new
        limit to change them."""
        return self._max_velocity

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {"dofs": self.dofs, "max_velocity": self.max_velocity}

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
        """``speed/lim``: the largest speed of a degree of freedom in the step ``dq`` ``(nv,)``
        over ``dt`` [s] relative to its limit (1 at the limit, above 1 broken; infinite for a
        motion against a zero limit)."""
        moved = np.abs(dq[self.dofs])
        allowed = self.max_velocity * dt
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(allowed > 0, moved / allowed, np.where(moved > 0, np.inf, 0.0))
        return {"speed/lim": float(ratios.max(initial=0.0))}


def is_number(value: Any) -> bool:
    """A real number, numpy's scalar types included, but not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def joint_dof_limits(
    model: mujoco.MjModel,
    joint: int,
    speed: Any,
    name: str,
    units: tuple[str, str] = ("m/s", "rad/s"),
) -> list[float]:
    """The per-DOF limits of ``joint`` from its given ``speed`` (in ``units``, linear and
    angular), checked against its type."""
    linear_unit, angular_unit = units
    kind = int(model.jnt_type[joint])
    if kind == mujoco.mjtJoint.mjJNT_FREE:
        values = list(speed) if isinstance(speed, Sequence | np.ndarray) else None
        if values is None or len(values) != 2 or not all(map(is_number, values)):
            raise InvalidParameter(
                f"{name} is a free joint's: give (linear [{linear_unit}], angular "
                f"[{angular_unit}]), got {speed!r}"
            )
        linear = positive(values[0], f"{name} linear", allow_zero=True)
        angular = positive(values[1], f"{name} angular", allow_zero=True)
        return [linear] * 3 + [angular] * 3
    if not is_number(speed):
        raise InvalidParameter(
            f"{name} must be a number [{angular_unit} or {linear_unit}], got {speed!r}"
        )
    v = positive(speed, name, allow_zero=True)
    return [v] * (3 if kind == mujoco.mjtJoint.mjJNT_BALL else 1)


def _model_velocity_limits(model: mujoco.MjModel) -> dict[int, list[float]]:
    limits = {}
    for i in range(model.nnumeric):
        name = model.numeric(i).name
        if name.startswith(CUSTOM_PREFIX):
            joint = any_joint_index(model, name.removeprefix(CUSTOM_PREFIX))
            data = [float(v) for v in model.numeric(i).data]
            is_free = int(model.jnt_type[joint]) == mujoco.mjtJoint.mjJNT_FREE
            limits[joint] = joint_dof_limits(model, joint, data if is_free else data[0], name)
    if not limits:
        raise MissingLimits(
            "the model carries no velocity limits (custom numeric 'max_velocity:JOINT'); "
            "pass max_velocity as a number or a mapping of joint names to numbers"
        )
    return limits
