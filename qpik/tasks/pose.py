"""PoseTask: bring a frame to a target position and orientation."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .. import se3
from .._util.validate import check_frame, cost_values, finite_array
from ..configuration import OBJECT_TYPES, Configuration, Frame, FrameKind, frame_id
from ..exceptions import InvalidParameter, InvalidTarget
from ..kernels import Example, KernelValue, Setting, compiled_kernel
from .task import Residual, Task, weighed_norm


class PoseErrorTask(Task):
    r"""A task whose error is a pose error, position rows 0-2 then orientation rows 3-5
    (:class:`PoseTask`, :class:`RelativePoseTask`): its costs, what it weighs, its goal error.

    A component of cost 0 is free: the step does not drive it, and :meth:`goal_error` leaves it
    out. ``position_cost=[1, 1, 0]`` frees the third axis. An orientation component is one of
    the rotation vector :math:`e_R = \log(R_{target} R^\top) = \theta u`, so
    ``orientation_cost=[1, 1, 0]`` is met when :math:`u` lies along the third axis (or
    :math:`\theta = 0`): the frame may differ from its target by a rotation about that axis
    alone. The costs are diagonal weights; the goal's norms are unweighted, in [m] and [rad].
    """

    def __init__(
        self,
        position_cost: npt.ArrayLike,
        orientation_cost: npt.ArrayLike,
        gain: float,
        priority: int,
        lm_damping: float = 0.0,
    ) -> None:
        position = cost_values(position_cost, "position_cost", 3)
        orientation = cost_values(orientation_cost, "orientation_cost", 3)
        super().__init__(position + orientation, gain, 6, priority=priority, lm_damping=lm_damping)

    def _rows_changed(self) -> None:
        rows = self._rows.tolist()
        self._position_rows = tuple(row for row in rows if row < 3)
        self._orientation_rows = tuple(row for row in rows if row >= 3)

    @property
    def position_cost(self) -> np.ndarray:
        """Weights of the position error's rows ``(3,)`` [1/m], settable (a scalar or
        ``(3,)``, each >= 0): the first three of :attr:`cost`."""
        return self.cost[:3]

    @position_cost.setter
    def position_cost(self, value: npt.ArrayLike) -> None:
        self._set_cost(cost_values(value, "position_cost", 3) + self._cost_values[3:])

    @property
    def orientation_cost(self) -> np.ndarray:
        """Weights of the orientation error's rows ``(3,)`` [1/rad], settable (a scalar or
        ``(3,)``, each >= 0): the last three of :attr:`cost`."""
        return self.cost[3:]

    @orientation_cost.setter
    def orientation_cost(self, value: npt.ArrayLike) -> None:
        self._set_cost(self._cost_values[:3] + cost_values(value, "orientation_cost", 3))

    @property
    def has_position(self) -> bool:
        """Whether some position component has a cost > 0, read-only (set by the costs)."""
        return len(self._position_rows) > 0

    @property
    def has_orientation(self) -> bool:
        """Whether some orientation component has a cost > 0, read-only (set by the costs)."""
        return len(self._orientation_rows) > 0

    def goal_error(self, config: Configuration) -> tuple[float, float]:
        """Norms of the position [m] and orientation [rad] errors over the components the task
        weighs (:func:`weighed_norm`): 0 for a part it does not weigh at all."""
        error = self.error(config)
        return weighed_norm(error, self._position_rows), weighed_norm(error, self._orientation_rows)


@compiled_kernel(
    "pose",
    example=Example(
        "panda",
        {"frame": "ee", "position_cost": [1.0, 2.0, 0.5], "orientation_cost": [0.5, 1.0, 0.0],
         "gain": 0.5, "position": [0.4, 0.1, 0.5], "quaternion": [0.1, 0.9, 0.3, 0.2]},
    ),
)  # fmt: skip
class PoseTask(PoseErrorTask):
    r"""Drive a frame to a target pose in the world.

    Error (desired − current), position then orientation, both in the world frame:

    .. math::

        e = \begin{bmatrix} p_{target} - p \\ \log(R_{target} R^\top) \end{bmatrix},
        \qquad
        J = \begin{bmatrix} J_p \\ J_r^{-1}(e_R)\, J_\omega \end{bmatrix},

    where :math:`J_p, J_\omega` are the frame's world Jacobian rows and :math:`J_r^{-1}` the
    inverse right Jacobian of SO(3), which makes :math:`J` the exact derivative of :math:`-e`.

    ``frame`` and ``kind`` may be changed between steps; the target changes by
    :meth:`set_target`, and the rest is read-only.

    Args:
        frame: Name of the frame.
        kind: "body", "site" or "geom".
        position_cost: Weight of the position error [1/m], scalar or ``(3,)``; a component of 0
            is free (:class:`PoseErrorTask`).
        orientation_cost: Weight of the orientation error [1/rad], scalar or ``(3,)``; 0 makes a
            position-only task, a component of 0 frees it.
        gain: Fraction of the error asked for in one step, in (0, 1].
        priority: Level of the task, an int >= 0, 0 the highest.
        lm_damping: Levenberg-Marquardt scale >= 0: the step's :math:`\lambda^2` grows by
            ``lm_damping`` times the squared weighted error (:attr:`Task.lm_damping`).
    """

    scenario_type = "pose"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "frame": str,
        "kind": str,
        "position_cost": (float, list),
        "orientation_cost": (float, list),
        "gain": float,
        "priority": int,
        "lm_damping": float,
        "position": list,
        "quaternion": list,
    }

    @classmethod
    def from_scenario(
        cls, options: Mapping[str, Any], model: mujoco.MjModel, config: Configuration
    ) -> PoseTask:
        """Scenario keys: the constructor's, ``position`` (the target [m], world frame, required)
        and ``quaternion`` (``[w, x, y, z]``; default: the frame's orientation at the start)."""
        for key in ("frame", "position"):
            if key not in options:
                raise InvalidParameter(f"(pose) needs {key!r}")
        task = cls(**{k: v for k, v in options.items() if k not in TARGET_KEYS})
        task.set_target(scenario_target(options, config.frame_pose(task.frame, task.kind)))
        return task

    frame = Setting[str]()
    kind = Setting[FrameKind]()

    def __init__(
        self,
        frame: str,
        kind: FrameKind = "site",
        position_cost: npt.ArrayLike = 1.0,
        orientation_cost: npt.ArrayLike = 1.0,
        gain: float = 1.0,
        priority: int = 0,
        lm_damping: float = 0.0,
    ) -> None:
        check_frame(frame, kind)
        self.frame = frame
        self.kind = kind
        super().__init__(position_cost, orientation_cost, gain, priority, lm_damping)
        self._transform_target_to_world: np.ndarray | None = None
        self._target_quaternion: tuple[np.ndarray | None, np.ndarray] = (None, np.empty(4))

    @property
    def transform_target_to_world(self) -> np.ndarray | None:
        """The target pose (4x4, read-only), None until :meth:`set_target` is called."""
        return self._transform_target_to_world

    def set_target(self, transform_target_to_world: npt.ArrayLike) -> None:
        """Set the target pose, a 4x4 homogeneous transform (copied and validated).

        Build one from a position and an orientation with :func:`qpik.pose`:
        ``task.set_target(qpik.pose([0.3, 0.2, 0.4], quaternion=[0, 1, 0, 0]))`` (``[w, x, y,
        z]``, MuJoCo's order) or ``qpik.pose(position, rotation=R)`` with a 3x3 rotation ``R``.
        """
        self._transform_target_to_world = se3.read_only_transform(
            transform_target_to_world, "target"
        )

    def set_target_from_configuration(self, config: Configuration) -> None:
        """Set the target to the frame's current pose in ``config``."""
        self.set_target(config.frame_pose(self.frame, self.kind))

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        frame = frame_id(model, self.frame, self.kind)
        return {
            "kind": int(OBJECT_TYPES[self.kind]),
            "id": frame,
            "cost": self.cost,
            "gain": self.gain,
            "has_orientation": self.has_orientation,
        }

    def kernel_target(self) -> np.ndarray | None:
        return self._transform_target_to_world

    def kernel_targets(self, targets: np.ndarray) -> np.ndarray:
        if se3.are_transforms(targets):
            return targets.reshape(len(targets), 16).copy()
        return super().kernel_targets(targets)

    def kernel_settings(self) -> tuple[object, ...]:
        return self.frame, self.kind

    def error(self, config: Configuration) -> np.ndarray:
        return self._error(config, config.frame(self.frame, self.kind))

    def jacobian(self, config: Configuration) -> np.ndarray:
        frame = config.frame(self.frame, self.kind)
        return self._jacobian(config, frame, self._error(config, frame))

    def residual(self, config: Configuration) -> Residual:
        frame = config.frame(self.frame, self.kind)
        error = self._error(config, frame)
        return self._weigh(self._jacobian(config, frame, error), error)

    def _error(self, config: Configuration, frame: Frame) -> np.ndarray:
        target = self._transform_target_to_world
        if target is None:
            raise InvalidTarget(
                f"PoseTask on {self.kind} {self.frame!r} has no target: call set_target"
            )
        error = np.empty(6)
        np.subtract(target[:3, 3], frame.position, out=error[:3])
        quaternion = np.empty(4)  # per call, not a shared buffer: a task may serve many threads
        mujoco.mju_mat2Quat(quaternion, frame.rotation)
        mujoco.mju_negQuat(quaternion, quaternion)
        mujoco.mju_mulQuat(quaternion, self._quaternion_of(target), quaternion)
        mujoco.mju_quat2Vel(error[3:], quaternion, 1.0)
        return error

    def _quaternion_of(self, target: np.ndarray) -> np.ndarray:
        """The target's rotation as a quaternion, derived once per target (set_target, which
        a compiled loop calls each step, leaves it to the Python path); kept with its target,
        so a target set meanwhile by another thread is never paired with another's rotation."""
        held, quaternion = self._target_quaternion
        if held is not target:
            quaternion = np.empty(4)
            mujoco.mju_mat2Quat(quaternion, target[:3, :3].flatten())
            self._target_quaternion = (target, quaternion)
        return quaternion

    def _jacobian(self, config: Configuration, frame: Frame, error: np.ndarray) -> np.ndarray:
        nv = config.model.nv
        jacobian = np.empty((6, nv))
        if not self.has_orientation:
            config.frame_jacobian_into(frame, jacobian)
            return jacobian
        angular = np.empty((3, nv))
        frame.jacobian(config.model, config.data, jacobian[:3], angular, frame.id)
        np.dot(se3.right_jacobian_inverse(error[3:]), angular, out=jacobian[3:])
        return jacobian


TARGET_KEYS = ("position", "quaternion")
"""A scenario table's keys of a frame target."""


def scenario_target(options: Mapping[str, Any], start: np.ndarray) -> np.ndarray:
    """The 4x4 target of a scenario table: ``start`` with the table's ``position`` [m] and
    ``quaternion`` ``[w, x, y, z]`` where it gives them."""
    target = start.copy()
    if "position" in options:
        target[:3, 3] = finite_array(options["position"], "position", (3,))
    if "quaternion" in options:
        target[:3, :3] = se3.quaternion_to_rotation(options["quaternion"], "quaternion")
    return target
