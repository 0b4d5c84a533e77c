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

from .._util.readonly import ReadOnlyState, read_only_floats
from .._util.schema import ScenarioSchema, construct
from .._util.validate import cost_values, positive
from .._util.validate import gain as validate_gain
from .._util.validate import priority as validate_priority
from ..configuration import Configuration
from ..exceptions import InvalidParameter, InvalidShape, InvalidTarget, NonFiniteValue
from ..kernels import NO_TARGET, KernelValue, changed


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

    Cost, gain, priority and ``lm_damping`` may be set on a live task (``task.cost = 0.5``),
    each checked as the constructor checks it; the cost array stays read-only (set a new one,
    never write into it), as do the other arrays the built-in tasks hold and their copies'
    (:class:`~qpik._util.readonly.ReadOnlyState`); a target changes only by ``set_target``. A
    compiled plan takes a new cost or gain without being rebuilt while the rows of nonzero
    cost stay the same; a new set of such rows, or a new priority, rebuilds it.

    ``lm_damping`` is mink's Levenberg-Marquardt term: the step's damping grows with the
    task's weighted error, :math:`\lambda^2 \to \lambda^2 + \sum_i \mu_i` with
    :math:`\mu_i = \text{lm\_damping}_i \|W_i g_i e_i\|^2` summed over the tasks (one
    :math:`\lambda` for the whole step, every priority level included), so a task far from a
    target it cannot reach takes smaller, smoother steps.

    Args:
        cost: Weights of the error's rows, a scalar or ``(k,)``, each >= 0.
        gain: Fraction :math:`g \in (0, 1]` of the error asked for in one step.
        size: Number of rows :math:`k` of the error.
        name: How errors name ``cost``.
        priority: Level of the task, an int >= 0, 0 the highest; tasks of one level are
            weighted together, levels are solved in order.
        lm_damping: The Levenberg-Marquardt scale, >= 0 (0, the default, adds nothing).
    """

    registry: ClassVar[dict[str, type]] = {}
    _scalar_cost: ClassVar[str | None] = None
    """Why a class's cost must be one number (errors say so), or None: a scalar or ``(k,)``."""
    _cost: np.ndarray | None  # the cost's array, made from _cost_values when read
    _row_list: list[int] | None = None  # the rows of nonzero cost, set with the cost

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
        lm_damping: float = 0.0,
    ) -> None:
        self._size, self._cost_name = size, name
        self._priority = validate_priority(priority)
        self._lm_damping = positive(lm_damping, "lm_damping", allow_zero=True)
        self._gain = validate_gain(gain)
        self._set_cost(self._checked_cost(cost))

    def _checked_cost(self, value: npt.ArrayLike, read_back: bool = False) -> list[float]:
        """``value`` checked as a cost; ``read_back`` (the setter) also takes a one-number
        class's ``(k,)`` of one value, as :attr:`cost` reads, so ``task.cost = task.cost``."""
        name = self._cost_name
        if self._scalar_cost is not None and np.ndim(value) != 0:
            one_value = np.shape(value) == (self._size,) and len(set(np.ravel(value).tolist())) == 1
            if not (read_back and one_value):
                raise InvalidParameter(
                    f"{name} must be a scalar ({self._scalar_cost}), got {value!r}"
                )
        return cost_values(value, name, self._size)

    def _set_cost(self, values: list[float]) -> None:
        """Store a checked cost; its array (:attr:`cost`) and what the Python path weighs with
        are derived when next needed (:meth:`_reweigh`), so that a compiled loop setting a cost
        each step does not pay for them."""
        self._cost_values, self._cost = values, None
        kept = self._row_list
        if kept is None or len(kept) < self._size or 0.0 in values:  # else every row, as before
            rows = [row for row, value in enumerate(values) if value > 0.0]
            if rows != kept:
                self._row_list, self._rows = rows, np.array(rows, dtype=int)
                self._rows_changed()
        self._weighing = False
        self._tuning = (values, self._gain, self._lm_damping, self._priority)  # _retune(), inline
        changed()

    def _fresh_weights(self) -> None:
        """Derive the weights if the cost or the gain changed since they were."""
        if not self._weighing:
            self._reweigh()

    def _reweigh(self) -> None:
        """The weights the Python path applies (:meth:`_weigh`), from the cost and the gain."""
        self._all_rows = len(self._rows) == self._size
        cost = self.cost
        self._weights = cost if self._all_rows else cost[self._rows]
        self._gained = self._gain * self._weights
        self._unweighted = (
            self._all_rows and self._gain == 1.0 and all(v == 1.0 for v in self._cost_values)
        )
        self._weights_changed()
        self._weighing = True

    def _retune(self) -> None:
        """A new :meth:`kernel_tuning` tuple, counted in :data:`qpik.kernels.changes`."""
        self._tuning = (self._cost_values, self._gain, self._lm_damping, self._priority)
        changed()

    def _rows_changed(self) -> None:
        """Refresh what a subclass derives from the rows of nonzero cost (:attr:`_rows`)."""

    def _weights_changed(self) -> None:
        """Refresh what a subclass derives from the weights (cost and gain), when the Python
        path next weighs (:meth:`_reweigh`)."""

    @property
    def cost(self) -> np.ndarray:
        """Weights of the error's rows ``(k,)``, read-only; settable as a whole (a scalar or
        ``(k,)``, each >= 0), checked as in the constructor (a task whose cost is one number
        also takes the ``(k,)`` this reads)."""
        cost = self._cost
        if cost is None:
            cost = self._cost = read_only_floats(self._cost_values)
        return cost

    @cost.setter
    def cost(self, value: npt.ArrayLike) -> None:
        self._set_cost(self._checked_cost(value, read_back=True))

    @property
    def gain(self) -> float:
        """The gain in (0, 1], settable (checked as in the constructor)."""
        return self._gain

    @gain.setter
    def gain(self, value: float) -> None:
        self._set_gain(validate_gain(value))

    def _set_gain(self, gain: float) -> None:
        self._gain = gain
        self._weighing = False
        self._retune()

    @property
    def priority(self) -> int:
        """The task's level, 0 the highest, settable (an int >= 0; a compiled plan is rebuilt)."""
        return self._priority

    @priority.setter
    def priority(self, value: int) -> None:
        self._priority = validate_priority(value)
        self._retune()

    @property
    def lm_damping(self) -> float:
        r"""The Levenberg-Marquardt scale >= 0, settable: this task adds
        :math:`\mu = \text{lm\_damping}\,\|W g e\|^2` to the step's :math:`\lambda^2`."""
        return self._lm_damping

    @lm_damping.setter
    def lm_damping(self, value: float) -> None:
        self._lm_damping = positive(value, "lm_damping", allow_zero=True)
        self._retune()

    def kernel_tuning(self) -> tuple[list[float], float, float, int]:
        """``(cost, gain, lm_damping, priority)`` as stored, the cost a list of floats: a new
        tuple whenever a setter runs, so a compiled plan sees a change by the tuple's identity
        (and looks only when :data:`qpik.kernels.changes` moved)."""
        return self._tuning

    def at_priority(self, priority: int) -> Task:
        """A copy of this task at level ``priority`` (an int >= 0), e.g. to run a hierarchy's
        tasks weighted at one level. The copy is shallow: it shares the target until either's
        ``set_target``."""
        task = copy.copy(self)
        task.priority = priority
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

    def kernel_targets(self, targets: np.ndarray) -> np.ndarray:
        """The kernel targets ``(T, size)`` of ``T`` targets ``(T, ...)`` (each what
        ``set_target`` takes): each one's :meth:`kernel_target` after ``set_target``, taken on a
        copy of this task, so each is checked as ``set_target`` checks it and this task keeps its
        own (``(T, 0)`` for a task with no kernel target). A subclass may check all at once, to
        the same result.

        Raises:
            QpikError: what ``set_target`` raises for the first target it rejects, its message
                prefixed by the target's row, "row 3: ...".
        """
        probe = copy.copy(self)
        rows = []
        for row, target in enumerate(targets):
            try:
                probe.set_target(target)  # type: ignore[attr-defined]
            except (InvalidShape, NonFiniteValue, InvalidTarget, InvalidParameter) as error:
                raise type(error)(f"row {row}: {error}") from error
            kernel = probe.kernel_target()
            rows.append(() if kernel is NO_TARGET else kernel)
        return np.array(rows, dtype=float).reshape(len(targets), -1)

    def residual(self, config: Configuration) -> Residual:
        """This task's weighted rows of the step's least-squares objective."""
        return self._weigh(self.jacobian(config), self.error(config))

    def _weigh(self, jacobian: np.ndarray, error: np.ndarray) -> Residual:
        self._fresh_weights()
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
