"""AxisAlignTask: turn a frame's local axis onto a world direction, its roll about it free."""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import read_only
from .._util.validate import check_frame, unit_vector
from ..configuration import OBJECT_TYPES, Configuration, Frame, FrameKind, frame_id
from ..exceptions import InvalidTarget
from ..kernels import Example, KernelValue, Setting, compiled_kernel
from .task import Task


class AxisTask(Task):
    r"""A task on the direction of a frame's local axis :math:`a_{local}` in the world,
    :math:`a = R\, a_{local}` (:class:`AxisAlignTask`, :class:`LookAtTask`): its frame, its axis,
    its scalar cost, and its goal, the angle :math:`\theta = \operatorname{atan2}(\|a \times d\|,
    a \cdot d) \in [0, \pi]` [rad] between :math:`a` and the direction :math:`d` it asks for.

    ``frame`` and ``kind`` may be changed between steps; the target (a direction, a point)
    changes by ``set_target``; the axis, cost and gain are read-only.
    """

    target_name: ClassVar[str]
    """What the target is, as errors name it."""

    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "frame": str,
        "kind": str,
        "axis": list,
        "cost": float,
        "gain": float,
        "priority": int,
    }

    _scalar_cost = "one weight of a world vector"

    frame = Setting[str]()
    kind = Setting[FrameKind]()

    def __init__(
        self,
        frame: str,
        kind: FrameKind,
        axis: npt.ArrayLike,
        target: npt.ArrayLike | None,
        cost: npt.ArrayLike,
        gain: float,
        priority: int,
    ) -> None:
        check_frame(frame, kind)
        self.frame = frame
        self.kind = kind
        self._axis = read_only(unit_vector(axis, "axis"))
        super().__init__(cost, gain, 3, priority=priority)
        self._target: np.ndarray | None = None
        if target is not None:
            self.set_target(target)

    @abc.abstractmethod
    def set_target(self, target: npt.ArrayLike) -> None:
        """Set the target ``(3,)`` (copied and validated)."""

    def kernel_target(self) -> np.ndarray | None:
        return self._target

    def _checked_target(self) -> np.ndarray:
        if self._target is None:
            raise InvalidTarget(
                f"{type(self).__name__} on {self.kind} {self.frame!r} has no {self.target_name}: "
                "call set_target"
            )
        return self._target

    @property
    def axis(self) -> np.ndarray:
        """The frame's local axis, unit ``(3,)`` (read-only)."""
        return self._axis

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {
            "kind": int(OBJECT_TYPES[self.kind]),
            "id": frame_id(model, self.frame, self.kind),
            "axis": self._axis,
            "cost": self.cost,
            "gain": self.gain,
        }

    def kernel_settings(self) -> tuple[object, ...]:
        return self.frame, self.kind

    def goal_error(self, config: Configuration) -> tuple[float, float]:
        """0 [m] and the angle :math:`\\theta` [rad] between the axis and its direction (0 for
        a task of cost 0, which asks for nothing)."""
        if len(self._rows) == 0:
            return 0.0, 0.0
        error = self.error(config)
        axis = self.world_axis(config.frame(self.frame, self.kind))
        return 0.0, axis_angle(axis, error + axis)

    def world_axis(self, frame: Frame) -> np.ndarray:
        """:math:`a = R\\, a_{local}` ``(3,)``, unit, in the world frame."""
        return frame.rotation.reshape(3, 3) @ self._axis


def axis_angle(axis: np.ndarray, direction: np.ndarray) -> float:
    r"""The angle [rad] between two unit vectors :math:`a, d`,
    :math:`\operatorname{atan2}(\|a \times d\|, a \cdot d)`."""
    cross = np.cross(axis, direction)
    return math.atan2(math.sqrt(float(cross @ cross)), float(axis @ direction))


@compiled_kernel(
    "axis_align",
    example=Example(
        "panda",
        {"frame": "ee", "axis": [0.2, -0.1, 1.0], "direction": [0.3, 0.5, -0.8], "cost": 0.7,
         "gain": 0.5},
    ),
)  # fmt: skip
class AxisAlignTask(AxisTask):
    r"""Turn a frame's local axis onto a world direction; the roll about the axis stays free.

    With :math:`a = R\, a_{local}` the axis in the world and :math:`d` the unit direction, the
    error (desired − current) is their difference, and its Jacobian the motion of :math:`a`
    under the frame's angular velocity :math:`\dot a = \omega \times a`:

    .. math::

        e = d - a, \qquad J = -[a]_\times J_\omega
        \quad (\text{column } j \text{ of } J \text{ is } J_{\omega, j} \times a),

    with :math:`J_\omega` the frame's world angular Jacobian. :math:`J` has rank 2 (at most):
    a rotation about :math:`a` itself, the roll, leaves :math:`a` and so :math:`e` unchanged,
    and the task neither drives nor holds it. :math:`\|e\| = 2 \sin(\theta/2)` grows with the
    angle :math:`\theta \in [0, \pi]`, so :math:`\tfrac12\|e\|^2 = 1 - a \cdot d` has no
    stationary point but alignment and the antipode :math:`a = -d`, where :math:`e = 2d` is
    along :math:`a`, out of :math:`J`'s range: the step there is zero, and any other task's
    motion (or a restart) moves it off. A full Gauss-Newton step turns :math:`a` by
    :math:`\sin\theta` toward :math:`d`, so the angle falls as
    :math:`\theta \to \theta - \sin\theta \approx \theta^3/6`. Its goal is :math:`\theta` [rad],
    an orientation error (:class:`AxisTask`).

    Args:
        frame: Name of the frame.
        kind: "body", "site" or "geom".
        axis: The frame's local axis ``(3,)``, nonzero, normalised.
        direction: The world direction ``(3,)``, nonzero, normalised; None: none until
            :meth:`set_target`.
        cost: Weight of the error [1/rad], a scalar >= 0.
        gain: Fraction of the error asked for in one step, in (0, 1].
        priority: Level of the task, an int >= 0, 0 the highest.

    Raises:
        InvalidParameter: for a zero ``axis`` or ``direction``, or a cost that is not a scalar.
        NonFiniteValue: for NaN or infinite values.
    """

    scenario_type = "axis_align"
    scenario_keys: ClassVar[Mapping[str, Any]] = {**AxisTask.scenario_keys, "direction": list}
    target_name = "direction"

    def __init__(
        self,
        frame: str,
        kind: FrameKind = "site",
        axis: npt.ArrayLike = (0.0, 0.0, 1.0),
        direction: npt.ArrayLike | None = None,
        cost: npt.ArrayLike = 1.0,
        gain: float = 1.0,
        priority: int = 0,
    ) -> None:
        super().__init__(frame, kind, axis, direction, cost, gain, priority)

    @property
    def direction(self) -> np.ndarray | None:
        """The world direction, unit ``(3,)`` (read-only), None until :meth:`set_target`."""
        return self._target

    def set_target(self, target: npt.ArrayLike) -> None:
        """Set the world direction ``(3,)``, nonzero (copied and normalised)."""
        self._target = read_only(unit_vector(target, "direction"))

    def error(self, config: Configuration) -> np.ndarray:
        return self._checked_target() - self.world_axis(config.frame(self.frame, self.kind))

    def jacobian(self, config: Configuration) -> np.ndarray:
        frame = config.frame(self.frame, self.kind)
        nv = config.model.nv
        linear, angular = np.empty((3, nv)), np.empty((3, nv))
        frame.jacobian(config.model, config.data, linear, angular, frame.id)
        return np.cross(angular.T, self.world_axis(frame)).T
