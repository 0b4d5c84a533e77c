"""PostureTask: pull the configuration toward a reference posture."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .. import se3
from .._util.readonly import read_only
from .._util.validate import finite_array, finite_rows
from ..configuration import Configuration, start_configuration
from ..exceptions import InvalidParameter
from ..kernels import Example, KernelValue, compiled_kernel
from .task import Residual, Task


@compiled_kernel(
    "posture", example=Example("humanoid", {"cost": 0.1, "gain": 0.5, "free_joints": True})
)
class PostureTask(Task):
    r"""Drive the degrees of freedom toward a target configuration.

    .. math::

        e = q_{target} \ominus q \quad (\texttt{mj\_differentiatePos}), \qquad
        J = \mathrm{blockdiag}(I, \dots, J_l^{-1}(\phi_j), \dots),

    with :math:`J_l^{-1}(\phi) = J_r^{-1}(\phi)^\top` on the three rotational degrees of
    freedom of each ball and free joint, and the identity elsewhere. That Jacobian is exact:
    MuJoCo takes a ball's error in the current rotation's own frame,
    :math:`\phi = \log(R^\top R_{target})`, and moves it by :math:`R \gets R \exp(\delta)`, so

    .. math::

        \log\big(\exp(-\delta) \exp(\phi)\big) \approx \phi - J_l^{-1}(\phi)\, \delta.

    A free joint's translation is taken and moved in the world frame: its block is the identity.

    A floating base is left alone by default: the six degrees of freedom of each free joint get
    cost 0, so the posture does not drag the robot back to where its target stands
    (``free_joints=True`` weighs them like the others).

    Args:
        model: The MuJoCo model.
        cost: Weight per degree of freedom, scalar or ``(nv,)``.
        gain: Fraction of the error asked for in one step, in (0, 1].
        priority: Level of the task, an int >= 0, 0 the highest.
        free_joints: Whether free joints are weighed too; if False a scalar ``cost`` leaves them
            at 0, and a ``(nv,)`` cost must be 0 on them.
        keyframe: Name of the keyframe to start the target at; by default the keyframe "home"
            if the model has one, else its first keyframe if it has any, else ``model.qpos0``.
        lm_damping: Levenberg-Marquardt scale >= 0: the step's :math:`\lambda^2` grows by
            ``lm_damping`` times the squared weighted error (:attr:`Task.lm_damping`).

    Raises:
        UnknownKeyframe: if the model has no keyframe ``keyframe``.
        InvalidParameter: if a ``(nv,)`` cost weighs a free joint while ``free_joints`` is False.
    """

    _model: mujoco.MjModel

    scenario_type = "posture"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "cost": (float, list),
        "gain": float,
        "priority": int,
        "lm_damping": float,
        "free_joints": bool,
        "keyframe": str,
        "target": list,
    }

    @classmethod
    def from_scenario(
        cls, options: Mapping[str, Any], model: mujoco.MjModel, config: Configuration
    ) -> PostureTask:
        """Scenario keys: the constructor's, and ``target`` (default: as the constructor's)."""
        task = cls(model, **{k: v for k, v in options.items() if k != "target"})
        if "target" in options:
            task.set_target(options["target"])
        return task

    def __init__(
        self,
        model: mujoco.MjModel,
        cost: npt.ArrayLike = 1e-2,
        gain: float = 1.0,
        priority: int = 0,
        free_joints: bool = False,
        keyframe: str | None = None,
        lm_damping: float = 0.0,
    ) -> None:
        self._model = model
        self._free_joints = bool(free_joints)
        self._rotations = []
        for joint in range(model.njnt):
            kind, dof = int(model.jnt_type[joint]), int(model.jnt_dofadr[joint])
            if kind == mujoco.mjtJoint.mjJNT_FREE:
                self._rotations.append(dof + 3)
            elif kind == mujoco.mjtJoint.mjJNT_BALL:
                self._rotations.append(dof)
        self._identity = np.eye(model.nv)
        self._identity.flags.writeable = False
        super().__init__(cost, gain, model.nv, priority=priority, lm_damping=lm_damping)
        self.set_target(start_configuration(model, keyframe))

    def _checked_cost(self, value: npt.ArrayLike, read_back: bool = False) -> list[float]:
        """A free joint's six costs are 0 unless ``free_joints``; a cost vector that weighs one
        then raises."""
        costs = super()._checked_cost(value, read_back)
        model = self._model
        for joint in np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE):
            dof = int(model.jnt_dofadr[joint])
            if not self._free_joints:
                if np.ndim(value) and any(c > 0.0 for c in costs[dof : dof + 6]):
                    raise InvalidParameter(
                        f"cost weighs free joint {model.joint(joint).name!r} (degrees of "
                        f"freedom {dof}..{dof + 5}) but free_joints is False: pass "
                        "free_joints=True to weigh it, or cost 0 there"
                    )
                costs[dof : dof + 6] = [0.0] * 6
        return costs

    def _rows_changed(self) -> None:
        self._weighs_rotations = any(
            np.any(self.cost[dof : dof + 3] > 0.0) for dof in self._rotations
        )

    def _weights_changed(self) -> None:
        self._weighted_identity = self._identity[self._rows] * self._weights[:, None]
        self._weighted_identity.flags.writeable = False

    @property
    def free_joints(self) -> bool:
        """Whether free joints are weighed, read-only: make a new task to change it."""
        return self._free_joints

    @property
    def target(self) -> np.ndarray:
        """The target configuration ``(nq,)``, read-only: change it with :meth:`set_target`."""
        return self._target

    def set_target(self, q: npt.ArrayLike) -> None:
        """Set the target configuration ``(nq,)`` (copied and validated)."""
        self._target = read_only(finite_array(q, "posture target", (self._model.nq,)))

    def kernel_targets(self, targets: np.ndarray) -> np.ndarray:
        if finite_rows(targets, (self._model.nq,)):
            return targets.copy()
        return super().kernel_targets(targets)

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        rotations = self._rotations if self._weighs_rotations else []
        return {"cost": self.cost, "gain": self.gain, "rotations": rotations}

    def kernel_target(self) -> np.ndarray:
        return self._target

    def error(self, config: Configuration) -> np.ndarray:
        error = np.empty(self._model.nv)
        mujoco.mj_differentiatePos(self._model, error, 1.0, config.data.qpos, self.target)
        return error

    def jacobian(self, config: Configuration) -> np.ndarray:
        return self._jacobian(self.error(config))

    def _jacobian(self, error: np.ndarray) -> np.ndarray:
        if not self._rotations:
            return self._identity
        jacobian = np.eye(self._model.nv)
        for dof in self._rotations:
            jacobian[dof : dof + 3, dof : dof + 3] = se3.right_jacobian_inverse(
                error[dof : dof + 3]
            ).T
        return jacobian

    def residual(self, config: Configuration) -> Residual:
        error = self.error(config)
        if self._weighs_rotations:
            return self._weigh(self._jacobian(error), error)
        self._fresh_weights()
        target = self._gained * (error if self._all_rows else error[self._rows])
        return Residual(self._weighted_identity, target, error)
