"""KineticEnergyTask: weigh the step by the model's inertia, ½ c² Δqᵀ M(q) Δq."""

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

SMALLEST_PIVOT = mujoco.mjMINVAL
"""The least pivot of the inertia's Cholesky factor (``mju_cholFactor``'s ``mindiag``): a degree
of freedom without inertia is weighed as if it had this much."""


@compiled_kernel("kinetic_energy", example=Example("humanoid", {"cost": 0.3}), jacobian="metric")
class KineticEnergyTask(Task):
    r"""Ask for the step of least kinetic energy: moving a heavy link costs more than a light one.

    With :math:`M(q)` the joint-space inertia matrix (``mj_crb``, its columns by ``mj_mulM``) and
    :math:`M = L L^\top` its Cholesky factorisation (``mju_cholFactor``, :math:`L` lower
    triangular), the task's rows are

    .. math::

        e = 0, \qquad J = L^\top, \qquad
        \tfrac12 \|c\, (J \Delta q - g e)\|^2 = \tfrac12 c^2\, \Delta q^\top M(q)\, \Delta q,

    :math:`c^2 dt^2` times the kinetic energy :math:`\tfrac12 \dot q^\top M \dot q` of the step's
    velocity :math:`\dot q = \Delta q / dt`. Like :class:`DampingTask` it pulls toward no
    configuration and sets no goal (:meth:`goal_error` is None), but its weights are the
    model's inertia at the current configuration, couplings included: alone with the goal
    tasks' rows :math:`A, b` the unconstrained step is
    :math:`\Delta q = (A^\top A + c^2 M + \lambda^2 I)^{-1} A^\top b`, which for a small
    :math:`c` and :math:`\lambda` tends to the inertia-weighted (dynamically consistent)
    least-squares step :math:`M^{-1} A^\top (A M^{-1} A^\top)^{-1} b` of a redundant robot.

    :math:`J` is a metric, not the derivative of :math:`e`. :math:`M` is computed afresh at
    each step; ``mj_crb`` writes it (and ``crb``) into the configuration's ``data``.

    Args:
        model: The MuJoCo model.
        cost: :math:`c` [1/(√kg m)], a scalar >= 0: :math:`\Delta q^\top M \Delta q` is in
            [kg m²] for hinges [rad] and slides [m] alike.
        priority: Level of the task, an int >= 0, 0 the highest.

    Raises:
        InvalidParameter: for a cost that is not a scalar >= 0.
    """

    scenario_type = "kinetic_energy"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"cost": float, "priority": int}
    _scalar_cost = "it weighs M as a whole"

    def __init__(
        self, model: mujoco.MjModel, cost: npt.ArrayLike = 1e-2, priority: int = 0
    ) -> None:
        super().__init__(cost, 1.0, model.nv, priority=priority)
        self._model = model
        self._zero = read_only(np.zeros(model.nv))

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {"cost": self.cost, "smallest_pivot": SMALLEST_PIVOT}

    def error(self, config: Configuration) -> np.ndarray:
        return self._zero

    def jacobian(self, config: Configuration) -> np.ndarray:
        """:math:`L^\\top` ``(nv, nv)``, upper triangular, with :math:`L L^\\top = M(q)`."""
        model, data, nv = config.model, config.data, config.model.nv
        mujoco.mj_crb(model, data)
        factor, unit, column = np.empty((nv, nv)), np.zeros(nv), np.empty(nv)
        for j in range(nv):  # M's column j, as the kernel makes it
            unit[j] = 1.0
            mujoco.mj_mulM(model, data, column, unit)
            unit[j] = 0.0
            factor[:, j] = column
        mujoco.mju_cholFactor(factor, SMALLEST_PIVOT)  # L in the lower triangle
        return np.triu(factor.T)
