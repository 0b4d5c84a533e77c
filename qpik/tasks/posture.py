"""PostureTask: pull the whole configuration toward a reference posture."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .._validate import finite_array
from ..configuration import Configuration
from .task import Residual, Task


class PostureTask(Task):
    r"""Drive every degree of freedom toward a target configuration.

    .. math::

        e = q_{target} \ominus q \quad (\texttt{mj\_differentiatePos}), \qquad J = I_{nv},

    exact for hinge and slide joints (the Jacobian of ball and free joints is identity to first
    order in the error).

    Args:
        model: The MuJoCo model.
        cost: Weight per degree of freedom, scalar or ``(nv,)``.
        gain: Fraction of the error asked for in one step, in (0, 1].
        priority: Level of the task, an int >= 0, 0 the highest.

    The target starts at the model's keyframe "home" if it has one, else ``model.qpos0``.
    """

    scenario_type = "posture"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "cost": (float, list),
        "gain": float,
        "priority": int,
        "target": list,
    }

    @classmethod
    def from_scenario(
        cls, options: Mapping[str, Any], model: mujoco.MjModel, config: Configuration
    ) -> PostureTask:
        """Scenario keys: the constructor's, and ``target`` (default: the "home" keyframe)."""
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
    ) -> None:
        super().__init__(cost, gain, model.nv, priority=priority)
        self.model = model
        self._identity = np.eye(model.nv)
        self._identity.flags.writeable = False
        self._weighted_identity = self._identity[self._rows] * self._weights[:, None]
        self._weighted_identity.flags.writeable = False
        home = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
        self.set_target(model.key_qpos[home] if home >= 0 else model.qpos0)

    @property
    def target(self) -> np.ndarray:
        """The target configuration ``(nq,)``, read-only: change it with :meth:`set_target`."""
        return self._target

    def set_target(self, q: npt.ArrayLike) -> None:
        """Set the target configuration ``(nq,)`` (copied and validated)."""
        target = finite_array(q, "posture target", (self.model.nq,))
        target.flags.writeable = False
        self._target = target

    def error(self, config: Configuration) -> np.ndarray:
        error = np.empty(self.model.nv)
        mujoco.mj_differentiatePos(self.model, error, 1.0, config.data.qpos, self.target)
        return error

    def jacobian(self, config: Configuration) -> np.ndarray:
        return self._identity

    def residual(self, config: Configuration) -> Residual:
        error = self.error(config)
        target = self._gained * (error if self._all_rows else error[self._rows])
        return Residual(self._weighted_identity, target, error)
