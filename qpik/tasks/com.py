"""ComTask: bring the whole model's centre of mass to a target point."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import read_only
from .._util.validate import finite_array, finite_rows
from ..configuration import Configuration
from ..exceptions import InvalidTarget
from ..kernels import Example, KernelValue, compiled_kernel
from .task import Task, weighed_norm


@compiled_kernel(
    "com",
    example=Example("humanoid", {"cost": [1.0, 2.0, 0.5], "gain": 0.5, "target": [0.05, 0.0, 0.9]}),
)
class ComTask(Task):
    r"""Drive the centre of mass of the whole model to a target in the world.

    .. math::

        e = c_{target} - c(q), \qquad c(q) = \frac{\sum_b m_b\, x_b(q)}{\sum_b m_b},
        \qquad J = \frac{\partial c}{\partial q} \quad (\texttt{mj\_jacSubtreeCom}, \text{ body 0}),

    where :math:`x_b` is body :math:`b`'s centre of mass in the world; :math:`c` is MuJoCo's
    ``data.subtree_com[0]``, which the configuration's ``mj_comPos`` keeps current. The model
    comes from the configuration, so one task serves any model.

    Args:
        cost: Weight per world axis [1/m], scalar or ``(3,)``; ``[1, 1, 0]`` holds the centre of
            mass over a point on the floor and leaves its height free.
        gain: Fraction of the error asked for in one step, in (0, 1].
        priority: Level of the task, an int >= 0, 0 the highest.
        lm_damping: Levenberg-Marquardt scale >= 0: the step's :math:`\lambda^2` grows by
            ``lm_damping`` times the squared weighted error (:attr:`Task.lm_damping`).
    """

    scenario_type = "com"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "cost": (float, list),
        "gain": float,
        "priority": int,
        "lm_damping": float,
        "target": list,
    }

    @classmethod
    def from_scenario(
        cls, options: Mapping[str, Any], model: mujoco.MjModel, config: Configuration
    ) -> ComTask:
        """Scenario keys: the constructor's, and ``target`` (the point [m], world frame; default:
        the centre of mass at the start)."""
        task = cls(**{k: v for k, v in options.items() if k != "target"})
        task.set_target(options.get("target", config.data.subtree_com[0]))
        return task

    def __init__(
        self,
        cost: npt.ArrayLike = 1.0,
        gain: float = 1.0,
        priority: int = 0,
        lm_damping: float = 0.0,
    ) -> None:
        super().__init__(cost, gain, 3, priority=priority, lm_damping=lm_damping)

    def _rows_changed(self) -> None:
        self._goal_rows = tuple(self._rows.tolist())
        self._target: np.ndarray | None = None

    @property
    def target(self) -> np.ndarray | None:
        """The target point ``(3,)`` [m] (read-only), None until :meth:`set_target` is called."""
        return self._target

    def set_target(self, xyz: npt.ArrayLike) -> None:
        """Set the target point ``(3,)`` [m] in the world frame (copied and validated)."""
        self._target = read_only(finite_array(xyz, "centre-of-mass target", (3,)))

    def kernel_targets(self, targets: np.ndarray) -> np.ndarray:
        if finite_rows(targets, (3,)):
            return targets.copy()
        return super().kernel_targets(targets)

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {"cost": self.cost, "gain": self.gain}

    def kernel_target(self) -> np.ndarray | None:
        return self._target

    def error(self, config: Configuration) -> np.ndarray:
        if self._target is None:
            raise InvalidTarget("ComTask has no target: call set_target")
        return self._target - config.data.subtree_com[0]

    def jacobian(self, config: Configuration) -> np.ndarray:
        jacobian = np.empty((3, config.model.nv))
        mujoco.mj_jacSubtreeCom(config.model, config.data, jacobian, 0)
        return jacobian

    def goal_error(self, config: Configuration) -> tuple[float, float]:
        """The norm [m] of the error on the axes the task weighs, and 0 (no orientation)."""
        return weighed_norm(self.error(config), self._goal_rows), 0.0
