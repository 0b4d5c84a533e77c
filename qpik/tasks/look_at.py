"""LookAtTask: point a frame's local axis at a point in the world."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import read_only
from .._util.validate import finite_array, finite_rows
from ..configuration import Configuration, Frame, FrameKind
from ..kernels import Example, KernelValue, compiled_kernel
from .axis_align import AxisTask

SHORTEST_SIGHT = mujoco.mjMINVAL
"""The least distance [m] from the frame to the point at which it has a direction: nearer, the
task asks for nothing (:class:`LookAtTask`)."""


@compiled_kernel(
    "look_at",
    example=Example(
        "humanoid",
        {"frame": "head", "kind": "body", "axis": [1.0, 0.2, -0.1], "point": [1.5, 0.4, 1.2],
         "cost": 0.8, "gain": 0.5},
    ),
)  # fmt: skip
class LookAtTask(AxisTask):
    r"""Point a frame's local axis at a point in the world; the roll about the axis stays free.

    With :math:`a = R\, a_{local}` the axis in the world, :math:`p` the frame's position and
    :math:`d = (p_{target} - p) / r`, :math:`r = \|p_{target} - p\|`, the unit direction to the
    point, the error is :math:`e = d - a` as in :class:`AxisAlignTask`, and :math:`d` moves with
    the frame too (:math:`\dot d = -P \dot p / r`, :math:`P = I - d d^\top`):

    .. math::

        e = d - a, \qquad J = \frac{1}{r} (I - d d^\top) J_p - [a]_\times J_\omega,

    with :math:`J_p, J_\omega` the frame's world linear and angular Jacobians. At alignment
    both terms move :math:`e` only across :math:`d`: :math:`J` has rank 2, and the roll about
    the axis is free. The antipode (the point behind the axis) is as
    :class:`AxisAlignTask`'s. Nearer than :data:`SHORTEST_SIGHT` to the point, the frame has no
    direction to it: there :math:`e = 0` and :math:`J = 0`, and the task asks for nothing.
    Its goal is the angle to the point [rad] (:class:`AxisTask`).

    Args:
        frame: Name of the frame.
        kind: "body", "site" or "geom".
        axis: The frame's local axis ``(3,)``, nonzero, normalised.
        point: The world point [m] ``(3,)``; None: none until :meth:`set_target`.
        cost: Weight of the error [1/rad], a scalar >= 0.
        gain: Fraction of the error asked for in one step, in (0, 1].
        priority: Level of the task, an int >= 0, 0 the highest.

    Raises:
        InvalidParameter: for a zero ``axis``, or a cost that is not a scalar.
        NonFiniteValue: for NaN or infinite values.
    """

    scenario_type = "look_at"
    scenario_keys: ClassVar[Mapping[str, Any]] = {**AxisTask.scenario_keys, "point": list}
    target_name = "point"

    def __init__(
        self,
        frame: str,
        kind: FrameKind = "site",
        axis: npt.ArrayLike = (0.0, 0.0, 1.0),
        point: npt.ArrayLike | None = None,
        cost: npt.ArrayLike = 1.0,
        gain: float = 1.0,
        priority: int = 0,
    ) -> None:
        super().__init__(frame, kind, axis, point, cost, gain, priority)

    @property
    def point(self) -> np.ndarray | None:
        """The world point [m] ``(3,)`` (read-only), None until :meth:`set_target`."""
        return self._target

    def set_target(self, target: npt.ArrayLike) -> None:
        """Set the world point [m] ``(3,)`` (copied and validated)."""
        self._target = read_only(finite_array(target, "point", (3,)))

    def kernel_targets(self, targets: np.ndarray) -> np.ndarray:
        if finite_rows(targets, (3,)):
            return targets.copy()
        return super().kernel_targets(targets)

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return super().kernel_parameters(model) | {"shortest_sight": SHORTEST_SIGHT}

    def error(self, config: Configuration) -> np.ndarray:
        frame = config.frame(self.frame, self.kind)
        axis = self.world_axis(frame)
        sight = self._sight(frame)
        distance = math.sqrt(float(sight @ sight))
        if distance < SHORTEST_SIGHT:
            return np.zeros(3)
        return sight / distance - axis

    def jacobian(self, config: Configuration) -> np.ndarray:
        frame = config.frame(self.frame, self.kind)
        nv = config.model.nv
        sight = self._sight(frame)
        distance = math.sqrt(float(sight @ sight))
        if distance < SHORTEST_SIGHT:
            return np.zeros((3, nv))
        linear, angular = np.empty((3, nv)), np.empty((3, nv))
        frame.jacobian(config.model, config.data, linear, angular, frame.id)
        direction = sight / distance
        projected = (linear - np.outer(direction, direction @ linear)) / distance
        return projected + np.cross(angular.T, self.world_axis(frame)).T

    def _sight(self, frame: Frame) -> np.ndarray:
        """:math:`p_{target} - p` ``(3,)`` [m]."""
        return self._checked_target() - frame.position
