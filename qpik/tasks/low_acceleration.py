"""LowAccelerationTask: penalise the change of the step from the one the configuration took last."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import read_only
from ..configuration import Configuration
from ..kernels import Example, KernelValue, compiled_kernel
from .task import Task


@compiled_kernel("low_acceleration", example=Example("panda", {"cost": 0.5}), jacobian="metric")
class LowAccelerationTask(Task):
    r"""Ask each step to repeat the one before: a smooth motion, with little joint acceleration.

    With :math:`\Delta q_{k-1}` the displacement the configuration last integrated
    (:attr:`qpik.Configuration.previous_dq`) and :math:`D = \mathrm{diag}(\text{cost})`,

    .. math::

        e = \Delta q_{k-1}, \qquad J = I_{nv}, \qquad
        \tfrac12 \|D (J \Delta q - e)\|^2 = \tfrac12 \|D (\Delta q - \Delta q_{k-1})\|^2,

    :math:`\tfrac12 dt^4 \|D \ddot q\|^2` for the finite-difference acceleration
    :math:`\ddot q = (\Delta q - \Delta q_{k-1}) / dt^2` at a constant timestep. A configuration
    without a previous step (fresh, or set by :meth:`qpik.Configuration.update`) gives
    :math:`e = 0, J = 0`: the task then does nothing. It sets no goal (:meth:`goal_error` is
    None). A free or ball joint's angular DOFs are compared in the body frame of each step, so
    for them :math:`\Delta q - \Delta q_{k-1}` is the change of the body-frame rotation rate.

    :math:`J` weighs the step; it is not the derivative of :math:`e`, which does not depend on
    :math:`q` but on the configuration's history.

    Args:
        model: The MuJoCo model.
        cost: Weight per degree of freedom [1/rad or 1/m], scalar or ``(nv,)``.
        priority: Level of the task, an int >= 0, 0 the highest.

    Raises:
        InvalidParameter: for a cost that is not >= 0.
    """

    scenario_type = "low_acceleration"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"cost": (float, list), "priority": int}

    def __init__(
        self, model: mujoco.MjModel, cost: npt.ArrayLike = 1e-2, priority: int = 0
    ) -> None:
        super().__init__(cost, 1.0, model.nv, priority=priority)
        self._model = model
        self._identity = read_only(np.eye(model.nv))
        self._none = read_only(np.zeros((model.nv, model.nv)))
        self._zero = read_only(np.zeros(model.nv))

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {"cost": self.cost}

    def error(self, config: Configuration) -> np.ndarray:
        """:math:`\\Delta q_{k-1}` ``(nv,)``, or 0 without a previous step."""
        previous = config.previous_dq
        return self._zero if previous is None else previous

    def jacobian(self, config: Configuration) -> np.ndarray:
        """:math:`I` ``(nv, nv)``, or 0 without a previous step."""
        return self._none if config.previous_dq is None else self._identity
