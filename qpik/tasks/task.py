"""Base class of all tasks: an error, its Jacobian, and the least-squares term they make."""

from __future__ import annotations

import abc
import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, NamedTuple, cast

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import ReadOnlyState, read_only
from .._util.schema import ScenarioSchema, construct
from .._util.validate import cost_vector
from .._util.validate import gain as validate_gain
from .._util.validate import priority as validate_priority
from ..configuration import Configuration
from ..kernels import NO_TARGET, KernelValue


class Residual(NamedTuple):
    r"""One task's share of the step objective :math:`\tfrac12 \|A \Delta q - b\|^2`.

    Attributes:
        jacobian: :math:`A = W J` ``(k, nv)``, rows of zero cost dropped.
        target: :math:`b = W g e` ``(k,)``.
        error: The task's unweighted error :math:`e` (all rows), desired minus current.
    """

    jacobian: np.ndarray
    target: np.ndarray
    error: np.ndarray


class Task(ReadOnlyState, ScenarioSchema, abc.ABC):
    r"""A task with error :math:`e(q)` (desired − current) and Jacobian :math:`J(q)`, with
    :math:`J \Delta q \approx e` to first order.

    Its term of the step objective is :math:`\tfrac12 \|W (J \Delta q - g e)\|^2` with
    :math:`W = \mathrm{diag}(\text{cost})` and gain :math:`g`.

    A subclass implements :meth:`error` and :meth:`jacobian`, and :meth:`goal_error` if it sets
    a goal that :func:`qpik.solve` should converge on; the base class weighs them into the step.
    A subclass that sets :attr:`scenario_type` and :attr:`scenario_keys` can be named in scenario
    files (its module must be imported first); :meth:`from_scenario` builds it from a table.

    Cost, gain and priority are read-only, as are the arrays the built-in tasks hold and their
    copies' (:class:`~qpik._util.readonly.ReadOnlyState`); a target changes only by ``set_target``.

    Args:
        cost: Weights of the error's rows, a scalar or ``(k,)``, each >= 0.
        gain: Fraction :math:`g \in (0, 1]` of the error asked for in one step.
        size: Number of rows :math:`k` of the error.
        name: How errors name ``cost``.
        priority: Level of the task, an int >= 0, 0 the highest; tasks of one level are
            weighted together, levels are solved in order.
    """

    registry: ClassVar[dict[str, type]] = {}

    @classmethod
    def from_scenario(
        cls, options: Mapping[str, Any], model: mujoco.MjModel, config: Configuration
    ) -> Task:
        """Build the task from a scenario table's ``options`` (checked against
        :attr:`scenario_keys`, ``type`` removed), at the scenario's start ``config``.

        The default passes the options to the constructor as keyword arguments, and ``model``
        first when the constructor takes one; a task with a target overrides this to set it.
        """
        task: Task = construct(cls, options, model)
        return task

    def __init__(
        self,
        cost: npt.ArrayLike,
        gain: float,
        size: int,
        name: str = "cost",
        priority: int = 0,
    ) -> None:
        self._priority = validate_priority(priority)
        self._cost = read_only(cost_vector(cost, name, size))
        self._gain = validate_gain(gain)
        self._rows = np.flatnonzero(self.cost > 0.0)
        self._all_rows = len(self._rows) == size
        self._weights = self.cost[self._rows]
        self._gained = self.gain * self._weights
        self._unweighted = self._all_rows and self.gain == 1.0 and bool(np.all(self.cost == 1.0))

    @property
    def cost(self) -> np.ndarray:
        """Weights of the error's rows ``(k,)``, read-only: make a new task to change them."""
        return self._cost

    @property
    def gain(self) -> float:
        """The gain in (0, 1], read-only: make a new task to change it."""
        return self._gain

    @property
    def priority(self) -> int:
        """The task's level, 0 the highest, read-only: make a new task to change it."""
        return self._priority

    def at_priority(self, priority: int) -> Task:
        """A copy of this task at level ``priority`` (an int >= 0), e.g. to run a hierarchy's
        tasks weighted at one level. The copy is shallow: it shares the target until either's
        ``set_target``."""
        task = copy.copy(self)
        task._priority = validate_priority(priority)
        return task

    def goal_error(self, config: Configuration) -> tuple[float, float] | None:
        """Distance to the task's goal: position [m] and orientation [rad], or None.

        :func:`qpik.solve` converges when every task's goal error is within the tolerances.
        None (the default) marks a task that only shapes the step, such as a posture. The
        built-in goals count only the rows the task weighs (cost > 0): a row of cost 0 is
        free, the step does not drive it, and the goal does not wait for it.
        """
        return None

    @abc.abstractmethod
    def error(self, config: Configuration) -> np.ndarray:
        """Error ``(k,)``, desired minus current."""

    @abc.abstractmethod
    def jacobian(self, config: Configuration) -> np.ndarray:
        r"""Jacobian ``(k, nv)`` with :math:`e(q \oplus \epsilon v) \approx e(q) - \epsilon J v`."""

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        """What this task's compiled kernel is made from, by parameter name; a class with a
        kernel (:mod:`qpik.kernels`) implements it.

        Raises:
            QpikError: only for what the Python path rejects too (an unknown frame name), which
                then raises it.
        """
        raise NotImplementedError(f"{type(self).__name__} has no compiled kernel")

    def kernel_target(self) -> np.ndarray | None:
        """The target as the compiled kernel takes it: the stored read-only array itself, which
        only the target's setter replaces; None while it has none; by default
        :data:`~qpik.kernels.NO_TARGET` (the task takes none)."""
        return NO_TARGET

    def kernel_settings(self) -> tuple[object, ...]:
        """The settings that may be replaced between steps (a compiled plan is rebuilt when they
        change); by default none."""
        return ()

    def residual(self, config: Configuration) -> Residual:
        """This task's weighted rows of the step's least-squares objective."""
        return self._weigh(self.jacobian(config), self.error(config))

    def _weigh(self, jacobian: np.ndarray, error: np.ndarray) -> Residual:
        if self._unweighted:
            return Residual(jacobian, error, error)
        if self._all_rows:
            return Residual(jacobian * self._weights[:, None], self._gained * error, error)
        rows = self._rows
        return Residual(jacobian[rows] * self._weights[:, None], self._gained * error[rows], error)


def weighed_norm(error: np.ndarray, rows: Sequence[int]) -> float:
    r""":math:`\sqrt{\sum_{i \in rows} e_i^2}`: the norm of ``error`` over ``rows`` (those a task
    weighs), summed in order as the compiled core sums it."""
    values = error.tolist()
    squares = 0.0
    for row in rows:
        squares += values[row] * values[row]
    return math.sqrt(squares)


SCENARIO_TASKS = cast("dict[str, type[Task]]", Task.registry)
"""Task classes by their scenario ``type``, filled as the classes are defined."""
