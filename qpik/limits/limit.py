"""Base class of limits: bounds on degrees of freedom, and linear rows on the whole step."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple, cast

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import ReadOnlyState
from .._util.schema import ScenarioSchema, construct
from ..configuration import Configuration, quiet_configuration
from ..exceptions import MissingLimits
from ..kernels import KernelValue, RowLabels


class Bounds(NamedTuple):
    r"""Box :math:`lower \le \Delta q_{dofs} \le upper` on some degrees of freedom.

    Attributes:
        dofs: Indices into the tangent space ``(n,)``, or the equivalent slice.
        lower: ``(n,)``, each <= 0 so that :math:`\Delta q = 0` is always allowed.
        upper: ``(n,)``, each >= 0.
    """

    dofs: np.ndarray | slice
    lower: np.ndarray
    upper: np.ndarray


class Equality(NamedTuple):
    r"""Rows :math:`M \Delta q = v` that every step must satisfy exactly.

    Attributes:
        matrix: :math:`M` ``(k, nv)``.
        vector: :math:`v` ``(k,)``.
        labels: A name per row for the binding-limit report, or None for ``"0"``, ``"1"``, ...
    """

    matrix: np.ndarray
    vector: np.ndarray
    labels: tuple[str, ...] | None = None


class Inequality(NamedTuple):
    r"""Rows :math:`M \Delta q \le v` that every step must satisfy.

    Attributes:
        matrix: :math:`M` ``(k, nv)``.
        vector: :math:`v` ``(k,)``, each >= 0 so that :math:`\Delta q = 0` is always allowed,
            or on a restoring row down to :math:`-r`: the step that undoes a violation (a
            collision pair below its margin asks to separate again).
        labels: A name per row for the binding-limit report, or None for ``"0"``, ``"1"``, ...
        restoring: :math:`r \ge 0`, a number or one per row ``(k,)``: how far below 0 a row's
            vector may go, so that a custom barrier can push back once violated (the restoring
            row of :class:`qpik.CollisionAvoidanceLimit`); None (the default) for none, every
            :math:`v \ge 0`. Where a custom limit's restoring rows make the QP infeasible, the
            step relaxes those that ask for motion to :math:`v = 0` ("no further out") and
            lists them in :attr:`qpik.StepResult.relaxed`.
    """

    matrix: np.ndarray
    vector: np.ndarray
    labels: tuple[str, ...] | None = None
    restoring: npt.ArrayLike | None = None


class Limit(ReadOnlyState, ScenarioSchema):
    """A constraint on the step: bounds on some degrees of freedom, equality rows, inequality rows.

    A limit implements the kinds it contributes; each of the others gives None, and adds nothing
    to the QP. It is named in the binding-limit report by :attr:`name`, and measures how far a
    step breaks it with :meth:`violation`. What the built-in limits are made from is read-only,
    arrays included (:class:`~qpik._util.readonly.ReadOnlyState`), but for the settings their
    docstrings say may be changed.

    Args:
        model: The MuJoCo model the limit belongs to; :func:`qpik.step` refuses a limit of
            another model than the configuration's. A subclass that does not call this
            constructor has none, and is not checked.
    """

    registry: ClassVar[dict[str, type]] = {}

    @classmethod
    def from_scenario(cls, options: Mapping[str, Any], model: mujoco.MjModel) -> Limit:
        """Build the limit from a scenario table's ``options`` (checked against
        :attr:`scenario_keys`, ``type`` removed): by default the constructor's keyword
        arguments, with ``model`` first when the constructor takes one."""
        limit: Limit = construct(cls, options, model)
        return limit

    def __init__(self, model: mujoco.MjModel | None = None) -> None:
        self._model = model

    @property
    def name(self) -> str:
        """How reports name this limit: its class name unless a subclass says otherwise."""
        return type(self).__name__

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        """How the step ``dq`` ``(nv,)`` from ``q`` ``(nq,)`` over ``dt`` [s] stands against this
        limit: each measure's label, with its unit in brackets, and its value.

        This default measures the largest excess of ``dq`` over the limit's own bounds and rows
        at ``q`` (0 when the step keeps them), labelled by :attr:`name`; the built-in limits
        report physical measures instead (range, speed, slip, wheel speed).
        """
        if self.model is None:
            raise MissingLimits(
                f"{self.name} has no model to measure a step against: pass the model to "
                "Limit.__init__, or override violation()"
            )
        config = quiet_configuration(self.model, q)
        excess = 0.0
        box = self.bounds(config, dt)
        if box is not None:
            step = dq[box.dofs]
            excess = max(excess, float(np.max(box.lower - step, initial=0.0)))
            excess = max(excess, float(np.max(step - box.upper, initial=0.0)))
        equality = self.equality(config, dt)
        if equality is not None:
            residual = np.abs(equality.matrix @ dq - equality.vector)
            excess = max(excess, float(np.max(residual, initial=0.0)))
        inequality = self.inequality(config, dt)
        if inequality is not None:
            residual = inequality.matrix @ dq - inequality.vector
            excess = max(excess, float(np.max(residual, initial=0.0)))
        return {self.name: excess}

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        """What this limit's compiled kernel is made from, by parameter name; a class with a
        kernel (:mod:`qpik.kernels`) implements it.

        Raises:
            QpikError: only for what the Python path rejects too, which then raises it.
        """
        raise NotImplementedError(f"{type(self).__name__} has no compiled kernel")

    def kernel_labels(self) -> RowLabels:
        """The labels of the rows its compiled kernel gives, as its own rows carry them; by
        default none."""
        return RowLabels()

    def kernel_settings(self) -> tuple[object, ...]:
        """The settings that may be replaced between steps (a compiled plan is rebuilt when they
        change); by default none."""
        return ()

    def bounds(self, config: Configuration, dt: float) -> Bounds | None:
        """Bounds on the step from ``config`` over a timestep ``dt`` [s], or None."""
        return None

    def yielding_bounds(
        self, config: Configuration, dt: float, lower: np.ndarray, upper: np.ndarray
    ) -> Bounds | None:
        """Bounds that give way to the other limits' box, or None (the default).

        A step takes them after every limit's :meth:`bounds`, with the intersection of those
        boxes, ``lower <= dq <= upper`` ``(nv,)`` (``-inf``, ``+inf`` where nothing bounds a
        DOF; read, never written), so they need not allow ``dq = 0``: they must only meet that
        box, as :class:`qpik.AccelerationLimit`'s do. A limit gives its bounds here or in
        :meth:`bounds`, not both.
        """
        return None

    def equality(self, config: Configuration, dt: float) -> Equality | None:
        """Equality rows on the step from ``config`` over a timestep ``dt`` [s], or None."""
        return None

    def inequality(self, config: Configuration, dt: float) -> Inequality | None:
        """Inequality rows on the step from ``config`` over a timestep ``dt`` [s], or None."""
        return None


SCENARIO_LIMITS = cast("dict[str, type[Limit]]", Limit.registry)
"""Limit classes by their scenario ``type``, filled as the classes are defined."""


def integrated(model: mujoco.MjModel, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    r""":math:`q \oplus \Delta q` ``(nq,)``, a new array (``mj_integratePos``): the configuration a
    limit's ``violation`` measures after the step."""
    after = np.array(q, dtype=float)
    mujoco.mj_integratePos(model, after, np.asarray(dq, dtype=float), 1.0)
    return after
