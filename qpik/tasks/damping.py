"""DampingTask: penalise each degree of freedom's step, with its own weight."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from ..configuration import Configuration
from ..kernels import Example, KernelValue, compiled_kernel
from .task import Residual, Task


@compiled_kernel("damping", example=Example("panda", {"cost": 0.1}), jacobian="metric")
class DampingTask(Task):
    r"""Ask every degree of freedom to stay where it is, weighted per degree of freedom.

    .. math::

        e = 0, \qquad J = I_{nv}, \qquad
        \tfrac12 \|D (J \Delta q - g e)\|^2 = \tfrac12 \|D \Delta q\|^2,
        \quad D = \mathrm{diag}(\text{cost}).

    It is a per-DOF Levenberg-Marquardt damping: alone with the goal tasks' rows :math:`A, b`
    and the step's damping :math:`\lambda`, the unconstrained step is
    :math:`\Delta q = (A^\top A + D^2 + \lambda^2 I)^{-1} A^\top b`. Unlike a posture task it
    pulls toward no configuration, so a DOF with a high cost moves less but does not drift back.
    It sets no goal (:meth:`goal_error` is None).

    Args:
        model: The MuJoCo model.
        cost: Weight per degree of freedom [1/rad or 1/m], scalar or ``(nv,)``.
        priority: Level of the task, an int >= 0, 0 the highest.
    """

    scenario_type = "damping"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"cost": (float, list), "priority": int}

    def __init__(
        self, model: mujoco.MjModel, cost: npt.ArrayLike = 1e-2, priority: int = 0
    ) -> None:
        self._identity = np.eye(model.nv)
        self._identity.flags.writeable = False
        self._zero = np.zeros(model.nv)
        self._zero.flags.writeable = False
        super().__init__(cost, 1.0, model.nv, priority=priority)
        self._model = model

    def _weights_changed(self) -> None:
        self._weighted_identity = self._identity[self._rows] * self._weights[:, None]
        self._weighted_identity.flags.writeable = False
        self._zero_rows = self._zero[: len(self._rows)]

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {"cost": self.cost}

    def error(self, config: Configuration) -> np.ndarray:
        return self._zero

    def jacobian(self, config: Configuration) -> np.ndarray:
        return self._identity

    def residual(self, config: Configuration) -> Residual:
        self._fresh_weights()
        return Residual(self._weighted_identity, self._zero_rows, self._zero)
