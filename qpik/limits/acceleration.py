"""AccelerationLimit: cap the change of each degree of freedom's step from the step before."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import read_only
from .._util.validate import finite_array, positive
from ..configuration import Configuration
from ..exceptions import InvalidParameter
from ..joints import any_joint_index, compact_index, scalar_joints
from ..kernels import Example, KernelValue, compiled_kernel
from .joint_velocity import is_number, joint_dof_limits
from .limit import Bounds, Limit

UNITS = ("m/s²", "rad/s²")
"""The units of a free joint's (linear, angular) acceleration limits."""


@compiled_kernel("acceleration", example=Example("panda", {"max_acceleration": 20.0}))
class AccelerationLimit(Limit):
    r"""Bound each degree of freedom's change of step: :math:`|\Delta q_i - \Delta q_{k-1,i}|
    \le a_i\,dt^2`.

    :math:`\Delta q_{k-1}` is the displacement the configuration last integrated
    (:attr:`qpik.Configuration.previous_dq`), so :math:`(\Delta q - \Delta q_{k-1}) / dt^2` is
    the step's finite-difference acceleration at a constant timestep. A configuration without a
    previous step (fresh, or set by :meth:`qpik.Configuration.update`) is not bounded (its
    bounds are infinite).

    The bounds give way to the other limits' (:meth:`qpik.Limit.yielding_bounds`): with
    :math:`[l_i, u_i]` the box of every other limit's bounds on a DOF (the position and velocity
    limits', ``-inf`` and ``+inf`` where none) they are

    .. math::

        \min(\Delta q_{k-1,i} - a_i dt^2,\ u_i) \le \Delta q_i \le
        \max(\Delta q_{k-1,i} + a_i dt^2,\ l_i),

    the acceleration box itself wherever it meets :math:`[l_i, u_i]`, and otherwise widened just
    enough to reach its nearest point (the step cannot brake or speed up fast enough, e.g. the
    velocity limit shrank, or the range end is near: the DOF is then held at that point). The
    other limits' boxes contain :math:`\Delta q = 0`, so their intersection is never empty, and
    the step stays feasible with the position and velocity limits whatever the acceleration
    limit. A DOF's bound is relaxed exactly when its width ``upper - lower`` exceeds
    :math:`2 a_i dt^2`. Equality and inequality rows (a base, collisions) are not seen: with
    them a step may be infeasible.

    Args:
        model: The MuJoCo model.
        max_acceleration: A scalar [rad/s² or m/s²] for every hinge and slide joint (ball and
            free joints are left unbounded); an array ``(nv,)``, one per degree of freedom (a
            free joint's world-frame linear, then body-frame angular ones); or a mapping from
            joint name to limit (a number, or ``(linear, angular)`` for a free joint) for some
            joints of any type.

    Raises:
        InvalidJoint: if a mapping names a joint the model does not have.
        InvalidParameter: if a limit is negative, not a number, or not a pair for a free joint.
        NonFiniteValue: if a limit is NaN or infinite.
    """

    scenario_type = "acceleration"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"max_acceleration": (float, dict, list)}

    def __init__(
        self,
        model: mujoco.MjModel,
        max_acceleration: float | npt.ArrayLike | Mapping[str, float | Sequence[float]],
    ) -> None:
        super().__init__(model)
        if isinstance(max_acceleration, Mapping):
            limits = {}
            for name, value in max_acceleration.items():
                joint = any_joint_index(model, name)
                limits[joint] = joint_dof_limits(
                    model, joint, value, f"max_acceleration[{name!r}]", UNITS
                )
            joints = sorted(limits)
            dofs = [model.jnt_dofadr[j] + np.arange(len(limits[j])) for j in joints]
            values = [v for j in joints for v in limits[j]]
        elif is_number(max_acceleration):
            a = positive(max_acceleration, "max_acceleration", allow_zero=True)  # type: ignore[arg-type]
            joints = scalar_joints(model)
            dofs = [np.array([model.jnt_dofadr[j]]) for j in joints]
            values = [a] * len(joints)
        elif isinstance(max_acceleration, Sequence | np.ndarray) and not isinstance(
            max_acceleration, str
        ):
            values = list(finite_array(max_acceleration, "max_acceleration", (model.nv,)))
            if min(values, default=0.0) < 0.0:
                raise InvalidParameter(f"max_acceleration must be >= 0, got {values}")
            dofs = [np.arange(model.nv)]
        else:
            raise InvalidParameter(
                f"max_acceleration must be a number, an array (nv,) = ({model.nv},), or a "
                f"mapping of joint names to numbers (a pair (linear, angular) for a free "
                f"joint); got {max_acceleration!r}"
            )
        self._dof_indices = read_only(
            np.concatenate(dofs).astype(int) if dofs else np.zeros(0, dtype=int)
        )
        self._max_acceleration = read_only(np.array(values, dtype=float))
        self._dofs = compact_index(self.dofs)
        self._unbounded = Bounds(
            self._dofs,
            read_only(np.full(len(self.dofs), -np.inf)),
            read_only(np.full(len(self.dofs), np.inf)),
        )

    @property
    def dofs(self) -> np.ndarray:
        """The degrees of freedom bounded, read-only: make a new limit to change them."""
        return self._dof_indices

    @property
    def max_acceleration(self) -> np.ndarray:
        """Acceleration limits [rad/s² or m/s²] of the degrees of freedom ``dofs``, read-only."""
        return self._max_acceleration

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {"dofs": self.dofs, "max_acceleration": self.max_acceleration}

    def yielding_bounds(
        self, config: Configuration, dt: float, lower: np.ndarray, upper: np.ndarray
    ) -> Bounds:
        previous = config.previous_dq
        if previous is None:
            return self._unbounded
        reach = self.max_acceleration * dt * dt
        last = previous[self.dofs]
        return Bounds(
            self._dofs,
            np.minimum(last - reach, upper[self.dofs]),
            np.maximum(last + reach, lower[self.dofs]),
        )

    def acceleration_violation(self, previous: np.ndarray, dq: np.ndarray, dt: float) -> float:
        """How far a step ``dq`` ``(nv,)`` after ``previous`` ``(nv,)`` over ``dt`` [s] passes
        ``a_max dt²`` [rad, m], or 0."""
        change = np.abs(dq[self.dofs] - previous[self.dofs])
        return float(np.max(change - self.max_acceleration * dt * dt, initial=0.0))

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        """Nothing: a step and its start do not say how the step changed from the one before
        (:meth:`acceleration_violation` measures that, given the previous step)."""
        return {}
