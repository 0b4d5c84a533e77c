"""PoseTask: bring a frame to a target position and orientation."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .. import se3
from .._validate import cost_vector
from ..configuration import Configuration, FrameKind, frame_id
from ..exceptions import InvalidParameter, InvalidTarget
from .task import Task


class PoseTask(Task):
    r"""Drive a frame to a target pose in the world.

    Error (desired − current), position then orientation, both in the world frame:

    .. math::

        e = \begin{bmatrix} p_{target} - p \\ \log(R_{target} R^\top) \end{bmatrix},
        \qquad
        J = \begin{bmatrix} J_p \\ J_r^{-1}(e_R)\, J_\omega \end{bmatrix},

    where :math:`J_p, J_\omega` are the frame's world Jacobian rows and :math:`J_r^{-1}` the
    inverse right Jacobian of SO(3), which makes :math:`J` the exact derivative of :math:`-e`.

    Args:
        frame: Name of the frame.
        kind: "body", "site" or "geom".
        position_cost: Weight of the position error [1/m], scalar or ``(3,)``.
        orientation_cost: Weight of the orientation error [1/rad], scalar or ``(3,)``; 0 makes a
            position-only task.
        gain: Fraction of the error asked for in one step, in (0, 1].
    """

    def __init__(
        self,
        frame: str,
        kind: FrameKind = "site",
        position_cost: npt.ArrayLike = 1.0,
        orientation_cost: npt.ArrayLike = 1.0,
        gain: float = 1.0,
    ) -> None:
        if not isinstance(frame, str):
            raise InvalidParameter(f"frame must be a frame name (str), got {frame!r}")
        if kind not in ("body", "site", "geom"):
            raise InvalidParameter(f"kind must be 'body', 'site' or 'geom', got {kind!r}")
        self.frame = frame
        self.kind: FrameKind = kind
        position = cost_vector(position_cost, "position_cost", 3)
        orientation = cost_vector(orientation_cost, "orientation_cost", 3)
        super().__init__(np.concatenate([position, orientation]), gain, 6)
        self.has_orientation = bool(np.any(self.cost[3:] > 0.0))
        self.transform_target_to_world: np.ndarray | None = None

    def set_target(self, transform_target_to_world: npt.ArrayLike) -> None:
        """Set the target pose, a 4x4 homogeneous transform (copied and validated)."""
        self.transform_target_to_world = se3.transform(transform_target_to_world, "target")

    def set_target_from_configuration(self, config: Configuration) -> None:
        """Set the target to the frame's current pose in ``config``."""
        self.set_target(config.frame_pose(self.frame, self.kind))

    def _target(self, config: Configuration) -> np.ndarray:
        if self.transform_target_to_world is None:
            frame_id(config.model, self.frame, self.kind)
            raise InvalidTarget(
                f"PoseTask on {self.kind} {self.frame!r} has no target: call set_target"
            )
        return self.transform_target_to_world

    def error(self, config: Configuration) -> np.ndarray:
        target = self._target(config)
        pose = config.frame_pose(self.frame, self.kind)
        return np.concatenate(
            [target[:3, 3] - pose[:3, 3], se3.orientation_error(target[:3, :3], pose[:3, :3])]
        )

    def jacobian(self, config: Configuration) -> np.ndarray:
        jacobian = config.frame_jacobian(self.frame, self.kind)
        if self.has_orientation:
            error = self.error(config)
            jacobian[3:] = se3.right_jacobian_inverse(error[3:]) @ jacobian[3:]
        return jacobian
