"""ConeLimit: keep a frame's local axis within an angle of a world direction."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import read_only
from .._util.validate import gain as validate_gain
from .._util.validate import positive, unit_vector
from ..configuration import OBJECT_TYPES, Configuration, FrameKind, frame_id, quiet_configuration
from ..exceptions import InvalidParameter
from ..kernels import Example, KernelValue, RowLabels, compiled_kernel
from ..tasks.axis_align import axis_angle
from .limit import Inequality, Limit, integrated


@compiled_kernel(
    "cone",
    example=Example(
        "panda",
        {"frame": "ee", "axis": [0.1, 0.2, 1.0], "direction": [0.2, -0.3, -1.0],
         "max_angle": 0.4, "gain": 0.8, "max_step": 0.03},
    ),
)  # fmt: skip
class ConeLimit(Limit):
    r"""Keep the angle between a frame's local axis and a world direction at most ``max_angle``.

    With :math:`a = R\, a_{local}` the axis in the world, :math:`d` the direction, their angle
    :math:`\theta = \operatorname{atan2}(\|a \times d\|, a \cdot d)` and
    :math:`u = (a \times d) / \|a \times d\|` the axis of the rotation that turns :math:`a`
    toward :math:`d`, a step of angular velocity :math:`\omega = J_\omega \Delta q` changes the
    angle by :math:`-u^\top \omega` to first order. The limit's one row lets a step close at
    most a fraction :math:`g` of the gap to the cone's edge and, outside the cone, asks the axis
    back, by at most :math:`s` [rad] a step (the restoring row of
    :class:`CollisionAvoidanceLimit`):

    .. math::

        -u^\top J_\omega\, \Delta q \le \max\left(g\, (\theta_{max} - \theta),\ -s\right).

    The row is exact to first order only: a step that turns the axis along the cone's edge
    gains a second-order angle, which the next step's row takes back, so the angle exceeds
    :math:`\theta_{max}` by at most about one step's gain, of order
    :math:`\|\omega_t\|^2 \cot\theta_{max} / 2` for a step :math:`\omega_t` along the edge
    (0.011 rad against a pull circling outside a 0.3 rad cone at the Panda's joint speeds).
    On the axis (:math:`a = d`) the row is :math:`0 \le g\theta_{max}`.
    At the antipode (:math:`a = -d`) the axis to turn about is undefined: exactly there the row
    is :math:`0 \le -s` and the step has no solution (the QP reports it); a rounding away, the
    row turns the axis back about whichever :math:`u` the rounding gives.

    Args:
        model: The MuJoCo model.
        frame: Name of the frame.
        kind: "body", "site" or "geom".
        axis: The frame's local axis ``(3,)``, nonzero, normalised.
        direction: The cone's world axis ``(3,)``, nonzero, normalised.
        max_angle: The cone's half-angle :math:`\theta_{max}` [rad], in (0, π).
        gain: Fraction :math:`g \in (0, 1]` of the gap to the edge a step may close.
        max_step: :math:`s` [rad], > 0: how far a step outside the cone turns the axis back.

    Raises:
        InvalidFrame: for a frame the model does not have; it lists those it has.
        InvalidParameter: for a zero axis or direction, or an angle, gain or step out of range.
        NonFiniteValue: for NaN or infinite values.
    """

    scenario_type = "cone"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "frame": str,
        "kind": str,
        "axis": list,
        "direction": list,
        "max_angle": float,
        "gain": float,
        "max_step": float,
    }

    def __init__(
        self,
        model: mujoco.MjModel,
        frame: str,
        kind: FrameKind = "site",
        axis: npt.ArrayLike = (0.0, 0.0, 1.0),
        direction: npt.ArrayLike = (0.0, 0.0, 1.0),
        max_angle: float = 0.5,
        gain: float = 1.0,
        max_step: float = 0.05,
    ) -> None:
        super().__init__(model)
        frame_id(model, frame, kind)  # an unknown frame raises here, naming those there are
        self._frame, self._kind = frame, kind
        self._axis = read_only(unit_vector(axis, "axis"))
        self._direction = read_only(unit_vector(direction, "direction"))
        self._max_angle = positive(max_angle, "max_angle")
        if not self._max_angle < math.pi:
            raise InvalidParameter(f"max_angle must be in (0, pi) [rad], got {self._max_angle}")
        self._gain = validate_gain(gain)
        self._max_step = positive(max_step, "max_step")
        self._label = f"{kind} {frame} cone"

    @property
    def frame(self) -> str:
        """The frame's name, read-only: make a new limit to change it."""
        return self._frame

    @property
    def kind(self) -> FrameKind:
        """The frame's kind, read-only."""
        return self._kind

    @property
    def axis(self) -> np.ndarray:
        """The frame's local axis, unit ``(3,)`` (read-only)."""
        return self._axis

    @property
    def direction(self) -> np.ndarray:
        """The cone's world axis, unit ``(3,)`` (read-only)."""
        return self._direction

    @property
    def max_angle(self) -> float:
        """The cone's half-angle [rad], read-only."""
        return self._max_angle

    @property
    def gain(self) -> float:
        """The gain in (0, 1], read-only."""
        return self._gain

    @property
    def max_step(self) -> float:
        """The most a step outside the cone turns the axis back [rad], read-only."""
        return self._max_step

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {
            "kind": int(OBJECT_TYPES[self._kind]),
            "id": frame_id(model, self._frame, self._kind),
            "axis": self._axis,
            "direction": self._direction,
            "max_angle": self._max_angle,
            "gain": self._gain,
            "max_step": self._max_step,
        }

    def kernel_labels(self) -> RowLabels:
        return RowLabels(inequalities=(self._label,))

    def inequality(self, config: Configuration, dt: float) -> Inequality:
        model, data = config.model, config.data
        frame = config.frame(self._frame, self._kind)
        axis = frame.rotation.reshape(3, 3) @ self._axis
        cross = np.cross(axis, self._direction)
        length = math.sqrt(float(cross @ cross))
        linear, angular = np.empty((3, model.nv)), np.empty((3, model.nv))
        frame.jacobian(model, data, linear, angular, frame.id)
        row = -(cross / length) @ angular if length > 0.0 else np.zeros(model.nv)
        gap = self._max_angle - math.atan2(length, float(axis @ self._direction))
        vector = np.array([max(self._gain * gap, -self._max_step)])
        return Inequality(row[None], vector, (self._label,))

    def angle(self, config: Configuration) -> float:
        """The angle [rad] between the frame's axis and the cone's direction."""
        rotation = config.frame(self._frame, self._kind).rotation.reshape(3, 3)
        return axis_angle(rotation @ self._axis, self._direction)

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        r"""``cone [rad]``: how far the angle exceeds ``max_angle`` at the configuration after
        the step, :math:`q \oplus \Delta q` (0 inside the cone)."""
        after = integrated(self.model, q, dq)
        return {
            "cone [rad]": max(
                0.0, self.angle(quiet_configuration(self.model, after)) - self._max_angle
            )
        }
