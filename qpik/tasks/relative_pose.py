"""RelativePoseTask: bring a frame to a target pose given in another, moving frame."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .. import se3
from .._util.readonly import read_only
from ..configuration import OBJECT_TYPES, Configuration, Frame, FrameKind, frame_id
from ..exceptions import InvalidParameter, InvalidTarget
from ..kernels import Example, KernelValue, Setting, compiled_kernel
from .pose import TARGET_KEYS, PoseErrorTask, PoseTask, scenario_target
from .task import Residual


@compiled_kernel(
    "relative_pose",
    example=Example(
        "humanoid",
        {"frame": "right_hand", "kind": "site", "root": "torso", "root_kind": "body",
         "position_cost": [1.0, 0.5, 2.0],
         "orientation_cost": 0.5, "gain": 0.5, "position": [0.3, -0.1, 0.1],
         "quaternion": [0.9, 0.1, -0.3, 0.2]},
    ),
)  # fmt: skip
class RelativePoseTask(PoseErrorTask):
    r"""Drive a frame to a target pose in the coordinates of a root frame; both may move.

    With the world poses :math:`(R_f, p_f)` of the frame and :math:`(R_r, p_r)` of the root,
    the frame's pose in the root is :math:`R = R_r^\top R_f`, :math:`p = R_r^\top (p_f - p_r)`.
    The error (desired − current), position then orientation, is in the root's coordinates:

    .. math::

        e = \begin{bmatrix} p_{target} - p \\ \log(R_{target} R^\top) \end{bmatrix},
        \qquad
        J = \begin{bmatrix}
            R_r^\top \left(J_{p,f} - J_{p,r} + [p_f - p_r]_\times J_{\omega,r}\right) \\
            J_r^{-1}(e_R)\, R_r^\top (J_{\omega,f} - J_{\omega,r})
        \end{bmatrix},

    with :math:`J_{p,\cdot}, J_{\omega,\cdot}` the frames' world Jacobian rows. It is the exact
    derivative of :math:`-e`: :math:`\dot p = R_r^\top(v_f - v_r - \omega_r \times (p_f -
    p_r))` and :math:`\dot R = [R_r^\top(\omega_f - \omega_r)]_\times R`, so the orientation
    rows are :class:`PoseTask`'s with the relative angular velocity in the root's coordinates.

    ``frame``, ``kind``, ``root`` and ``root_kind`` may be changed between steps; the target
    changes by :meth:`set_target`, and the rest is read-only.

    Args:
        frame: Name of the frame.
        kind: "body", "site" or "geom".
        root: Name of the frame whose coordinates the target is given in.
        root_kind: "body", "site" or "geom".
        position_cost: Weight of the position error [1/m], scalar or ``(3,)`` (root axes); a
            component of 0 is free (:class:`PoseErrorTask`).
        orientation_cost: Weight of the orientation error [1/rad], scalar or ``(3,)``; 0 makes a
            position-only task, a component of 0 frees it.
        gain: Fraction of the error asked for in one step, in (0, 1].
        priority: Level of the task, an int >= 0, 0 the highest.
        lm_damping: Levenberg-Marquardt scale >= 0: the step's :math:`\lambda^2` grows by
            ``lm_damping`` times the squared weighted error (:attr:`Task.lm_damping`).
    """

    scenario_type = "relative_pose"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        **PoseTask.scenario_keys,
        "root": str,
        "root_kind": str,
    }

    @classmethod
    def from_scenario(
        cls, options: Mapping[str, Any], model: mujoco.MjModel, config: Configuration
    ) -> RelativePoseTask:
        """Scenario keys: the constructor's (``kind`` default "site", ``root_kind`` "body"),
        ``position`` and ``quaternion`` (``[w, x, y, z]``)
        of the target in the root's coordinates (each by default the frame's at the start)."""
        for key in ("frame", "root"):
            if key not in options:
                raise InvalidParameter(f"(relative_pose) needs {key!r}")
        arguments = {"kind": "site", "root_kind": "body"} | {
            k: v for k, v in options.items() if k not in TARGET_KEYS
        }
        task = cls(**arguments)
        task.set_target(scenario_target(options, task.relative_pose(config)))
        return task

    frame = Setting[str]()
    kind = Setting[FrameKind]()
    root = Setting[str]()
    root_kind = Setting[FrameKind]()

    def __init__(
        self,
        frame: str,
        kind: FrameKind,
        root: str,
        root_kind: FrameKind,
        position_cost: npt.ArrayLike = 1.0,
        orientation_cost: npt.ArrayLike = 1.0,
        gain: float = 1.0,
        priority: int = 0,
        lm_damping: float = 0.0,
    ) -> None:
        for name, value, what in ((frame, kind, "frame"), (root, root_kind, "root")):
            if not isinstance(name, str) or not name:
                raise InvalidParameter(f"{what} must be a frame name (str), got {name!r}")
            if value not in ("body", "site", "geom"):
                raise InvalidParameter(
                    f"{what} kind must be 'body', 'site' or 'geom', got {value!r}"
                )
        self.frame, self.kind = frame, kind
        self.root, self.root_kind = root, root_kind
        super().__init__(position_cost, orientation_cost, gain, priority, lm_damping)
        self._transform_target_to_root: np.ndarray | None = None

    @property
    def transform_target_to_root(self) -> np.ndarray | None:
        """The target pose in the root (4x4, read-only), None until :meth:`set_target`."""
        return self._transform_target_to_root

    def set_target(self, transform_target_to_root: npt.ArrayLike) -> None:
        """Set the target pose of the frame in the root's coordinates, a 4x4 homogeneous
        transform (copied and validated)."""
        self._transform_target_to_root = read_only(
            se3.transform(transform_target_to_root, "target")
        )

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        frame = frame_id(model, self.frame, self.kind)
        root = frame_id(model, self.root, self.root_kind)
        return {
            "kind": int(OBJECT_TYPES[self.kind]),
            "id": frame,
            "root_kind": int(OBJECT_TYPES[self.root_kind]),
            "root_id": root,
            "cost": self.cost,
            "gain": self.gain,
            "has_orientation": self.has_orientation,
        }

    def kernel_target(self) -> np.ndarray | None:
        return self._transform_target_to_root

    def kernel_targets(self, targets: np.ndarray) -> np.ndarray:
        if se3.are_transforms(targets):
            return targets.reshape(len(targets), 16).copy()
        return super().kernel_targets(targets)

    def kernel_settings(self) -> tuple[object, ...]:
        return self.frame, self.kind, self.root, self.root_kind

    def relative_pose(self, config: Configuration) -> np.ndarray:
        """The frame's pose in the root's coordinates, ``transform_frame_to_root`` (4x4)."""
        rotation, position = self._relative(*self._frames(config))
        pose = np.eye(4)
        pose[:3, :3] = rotation
        pose[:3, 3] = position
        return pose

    def error(self, config: Configuration) -> np.ndarray:
        return self._error(*self._frames(config))

    def jacobian(self, config: Configuration) -> np.ndarray:
        frame, root = self._frames(config)
        return self._jacobian(config, frame, root, self._error(frame, root))

    def residual(self, config: Configuration) -> Residual:
        frame, root = self._frames(config)
        error = self._error(frame, root)
        return self._weigh(self._jacobian(config, frame, root, error), error)

    def _frames(self, config: Configuration) -> tuple[Frame, Frame]:
        return config.frame(self.frame, self.kind), config.frame(self.root, self.root_kind)

    @staticmethod
    def _relative(frame: Frame, root: Frame) -> tuple[np.ndarray, np.ndarray]:
        rotation_root = root.rotation.reshape(3, 3)
        rotation = rotation_root.T @ frame.rotation.reshape(3, 3)
        return rotation, rotation_root.T @ (frame.position - root.position)

    def _error(self, frame: Frame, root: Frame) -> np.ndarray:
        target = self._transform_target_to_root
        if target is None:
            raise InvalidTarget(
                f"RelativePoseTask on {self.kind} {self.frame!r} in {self.root_kind} "
                f"{self.root!r} has no target: call set_target"
            )
        rotation, position = self._relative(frame, root)
        error = np.empty(6)
        np.subtract(target[:3, 3], position, out=error[:3])
        error[3:] = se3.orientation_error(target[:3, :3], rotation)
        return error

    def _jacobian(
        self, config: Configuration, frame: Frame, root: Frame, error: np.ndarray
    ) -> np.ndarray:
        model, data, nv = config.model, config.data, config.model.nv
        frame_linear, frame_angular = np.empty((3, nv)), np.empty((3, nv))
        root_linear, root_angular = np.empty((3, nv)), np.empty((3, nv))
        frame.jacobian(model, data, frame_linear, frame_angular, frame.id)
        root.jacobian(model, data, root_linear, root_angular, root.id)
        rotation_root_t = root.rotation.reshape(3, 3).T
        offset = se3.skew(frame.position - root.position)
        jacobian = np.empty((6, nv))
        jacobian[:3] = rotation_root_t @ (frame_linear - root_linear + offset @ root_angular)
        angular = rotation_root_t @ (frame_angular - root_angular)
        if self.has_orientation:
            angular = se3.right_jacobian_inverse(error[3:]) @ angular
        jacobian[3:] = angular
        return jacobian
