"""Stepper: one configuration, tasks and limits bound once, stepped in a loop."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal

import numpy as np

from ._util.compatibility import check_same_model
from .compiled import CompiledStep, core_damping, eligible, plan_for
from .configuration import Configuration
from .exceptions import InvalidParameter
from .limits.limit import Limit
from .qp.damping import AdaptiveDamping
from .step import (
    StepResult,
    check_configuration,
    check_items,
    compiled_result,
    step_options,
    step_with,
)
from .tasks.task import Task

if TYPE_CHECKING:
    from .compiled import _Plan


class Stepper:
    r"""Steps one configuration with fixed tasks and limits, the arguments checked once.

    ``stepper.step()`` is ``qpik.step(config, tasks, dt, limits, damping=..., solver=...)``
    followed by ``config.integrate(result.dq)``, with the same answer (to 1e-12), for less of
    Python's time around each step: the arguments are checked here, once, and a compiled step
    (:mod:`qpik.compiled`) solves and integrates in one call into a record the stepper owns;
    the :class:`StepResult` is made only when :attr:`result` is read.

    Between steps the tasks' targets (``set_target``), costs and gains may change, and are
    seen by the next step; the lists of tasks and limits are fixed (make a new stepper for
    other ones). Where the compiled core does not take the step (a custom task or limit,
    another solver, a QP its DAQP does not solve) it is taken by the Python path, as
    :func:`qpik.step` takes it.

    A stepper, like its configuration, belongs to one thread at a time; threads stepping their
    own steppers run in parallel (the core releases the GIL while it steps). A step of a
    configuration while another thread's step, solve, track, integration or update of it runs
    raises :class:`ConcurrentUse`.

    Args:
        config: The configuration stepped, in place.
        tasks: Tasks to achieve, at least one.
        limits: Limits the step respects.
        dt: Timestep [s], > 0.
        damping: :math:`\lambda \ge 0`, "adaptive" or an :class:`AdaptiveDamping`, as in
            :func:`qpik.step`.
        solver: QP backend, by its qpsolvers name.

    Raises:
        InvalidParameter: for what :func:`qpik.step` rejects before it steps: a bad dt,
            damping or solver, a task or limit that is not one, or one of another model.
    """

    __slots__ = (
        "_adaptive",
        "_compiled",
        "_damping",
        "_dq",
        "_dt",
        "_options",
        "_plan",
        "_record",
        "_result",
        "_stepped",
        "config",
        "limits",
        "tasks",
    )

    def __init__(
        self,
        config: Configuration,
        tasks: Sequence[Task],
        limits: Sequence[Limit] = (),
        *,
        dt: float,
        damping: float | Literal["adaptive"] | AdaptiveDamping = 1e-2,
        solver: str = "daqp",
    ) -> None:
        self._options = step_options(dt, damping, "qp", solver, None)
        self._dt = self._options.dt
        check_configuration(config)
        check_items(tasks, Task, "tasks")
        check_items(limits, Limit, "limits")
        check_same_model(config.model, tasks, limits)
        self.config = config
        self.tasks: tuple[Task, ...] = tuple(tasks)
        self.limits: tuple[Limit, ...] = tuple(limits)
        damped = core_damping(self._options.damping)
        self._damping, self._adaptive = (0.0, None) if damped is None else damped
        self._compiled = (
            damped is not None
            and type(config) is Configuration
            and eligible(self.tasks, self.limits, "qp", solver)
        )
        self._plan: _Plan | None = None
        self._record = self._dq = np.empty(0)  # the plan's record, and dq in it (a view)
        self._stepped: _Plan | None = None  # the plan of the step in _record, if compiled
        self._result: StepResult | None = None

    def _bind(self) -> bool:
        """Take the configuration's plan (built, or rebuilt after a setting changed), targets
        current; False where the core cannot take this step (the Python path takes it)."""
        if not self._compiled:
            return False
        plan = plan_for(self.config, self.tasks, self.limits)
        if plan is None:
            return False
        if plan is not self._plan:
            self._plan, self._record = plan, np.empty(plan.layout.size)
            self._dq = self._record[: self.config.model.nv]
        return True

    def step(self, integrate: bool = True) -> np.ndarray:
        """Take one step; with ``integrate``, move the configuration by it
        (:meth:`Configuration.integrate`).

        Returns:
            The displacement ``dq`` ``(nv,)``, a new array.

        Raises:
            What :func:`qpik.step` and :meth:`Configuration.integrate` raise for this step
            (a missing target, a QP without solution).
        """
        plan = self._plan
        if (plan is not None and plan.sync()) or self._bind():
            plan, record = self._plan, self._record
            if plan.core.step_integrate(  # type: ignore[union-attr]
                self._dt, self._damping, self._adaptive, record, integrate
            ):
                self._stepped, self._result = plan, None
                return self._dq.copy()
        self._stepped = None
        self._result = result = step_with(self.config, self.tasks, self.limits, self._options)
        if integrate:
            self.config.integrate(result.dq)
        return result.dq

    @property
    def result(self) -> StepResult:
        """The :class:`StepResult` of the last step (as :func:`qpik.step` gives it), made on
        first access after the step.

        Raises:
            InvalidParameter: before the first step.
        """
        if self._result is None:
            plan = self._stepped
            if plan is None:
                raise InvalidParameter("the stepper has not stepped yet: call step() first")
            compiled = CompiledStep(plan, self._record.copy(), self._dt)
            self._result = compiled_result(self.config, compiled, "qp", self._options.solver)
        return self._result
