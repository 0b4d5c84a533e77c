"""JointPositionLimit: keep hinge and slide joints inside their ranges."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np

from .._validate import gain as validate_gain
from ..configuration import Configuration
from .limit import Bounds, Limit, compact_index, scalar_joints


class JointPositionLimit(Limit):
    r"""Bound each limited hinge and slide joint to its range.

    .. math::

        \min(0,\ g (q_{min} - q)) \le \Delta q \le \max(0,\ g (q_{max} - q))

    Inside the range this is :math:`g(q_{min} - q) \le \Delta q \le g(q_{max} - q)`; a joint
    already outside its range may move back in but not further out, so this limit alone never
    makes the QP infeasible. Each bound is moved an ulp or two toward zero, so that a step to it
    ends inside the range in floating point too (``q + (q_max - q)`` may round past ``q_max``).

    Args:
        model: The MuJoCo model; joints whose range is set (``limited``) are bounded.
        gain: Fraction of the distance to a bound allowed in one step, in (0, 1].
    """

    scenario_type = "joint_position"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"gain": float}

    def __init__(self, model: mujoco.MjModel, gain: float = 1.0) -> None:
        super().__init__(model)
        self._gain = validate_gain(gain)
        joints = [j for j in scalar_joints(model) if model.jnt_limited[j]]
        self.joints = np.array(joints, dtype=int)
        self._qpos = compact_index(model.jnt_qposadr[self.joints])
        self._dofs = compact_index(model.jnt_dofadr[self.joints])
        self._low = model.jnt_range[self.joints, 0].copy()
        self._high = model.jnt_range[self.joints, 1].copy()
        self._ends = np.stack([self._low, self._high])
        # The gain, and a shrink toward zero by at least one ulp: the rounded q_max - q can
        # exceed the exact difference by half an ulp, and q + (q_max - q) then round to one
        # ulp past q_max; x (1 - 2^-52) lies one or two ulps inside x, and q + it cannot.
        self._factor = self._gain * (1.0 - 2.0**-52)

    @property
    def gain(self) -> float:
        """The gain in (0, 1], read-only: make a new limit to change it."""
        return self._gain

    def bounds(self, config: Configuration, dt: float) -> Bounds:
        steps = self._ends - config.data.qpos[self._qpos]  # (2, n): to the low and high ends
        steps *= self._factor
        lower, upper = steps
        np.minimum(lower, 0.0, out=lower)
        np.maximum(upper, 0.0, out=upper)
        return Bounds(self._dofs, lower, upper)

    def range_violation(self, q: np.ndarray) -> float:
        """How far ``q`` ``(nq,)`` lies outside the ranges [rad or m]; 0 inside."""
        values = q[self._qpos]
        outside = np.maximum(self._low - values, values - self._high)
        return float(np.max(outside, initial=0.0))

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        """``range viol [rad]``: how far ``q`` ``(nq,)`` or the configuration after the step
        ``dq`` ``(nv,)`` lies outside the ranges [rad or m] (:meth:`range_violation`)."""
        after = q.copy()
        after[self._qpos] += dq[self._dofs]
        return {"range viol [rad]": max(self.range_violation(q), self.range_violation(after))}
