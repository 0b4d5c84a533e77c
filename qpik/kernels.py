"""The registry of compiled kernels: which built-in task or limit class runs in which C++ kernel.

A built-in class names its kernel with :func:`compiled_kernel` on the line above it; that line
is its registry entry, and the class's own methods say how its parameters reach the kernel:

* ``kernel_parameters(model)``: the values the kernel's factory reads, by name
  (``src/tasks/NAME.cpp`` or ``src/limits/NAME.cpp``, registered there under the same name);
* a task's ``kernel_target()``: its target as stored, a read-only array replaced (never written)
  by its setter, which the plan copies into the kernel whenever another array comes back;
  None while it has none (the Python path then raises), :data:`NO_TARGET` for a task that
  takes none;
* ``kernel_settings()``: the settings that may be replaced between steps (frame names, wheel
  and collision distances); when they change, the plan is rebuilt. Each is a :class:`Setting`
  or changes only where its class calls :func:`changed`, so that a plan compares them only
  after a change (:data:`changes`);
* a limit's ``kernel_labels()``: the binding report's labels of its rows (:class:`RowLabels`).

The compiled path (:mod:`qpik.compiled`) takes a step when every task and limit is exactly a
registered class (not a subclass). This module imports nothing of qpik's but ``_util.readonly``, so
that every task and limit module can import it.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Generic, Literal, NamedTuple, TypeVar, overload

import numpy as np

from ._util.readonly import read_only

KernelValue = float | int | bool | np.ndarray | Sequence[float] | Sequence[int]
"""A kernel parameter: a number, an int, a flag, or a sequence of numbers or ints."""

Jacobian = Literal["derivative", "partial", "metric"]
"""What a task's Jacobian is: "derivative", :math:`J = -\\partial e / \\partial q` in every
direction; "partial", that derivative along the degrees of freedom its rows touch, which are the
ones it drives (:class:`qpik.BaseHeadingTask`); "metric", :math:`J` weighs the step and
:math:`e` does not depend on :math:`q`: 0 (:class:`qpik.DampingTask`), or the configuration's
previous step (:class:`qpik.LowAccelerationTask`, 0 at a fresh configuration). Limits are
"derivative"."""


class Example(NamedTuple):
    """A working instance of a registered class, for the contract tests (tests/test_contract.py).

    Attributes:
        robot: A bundled robot's name, or MJCF text.
        scenario: A scenario table of the class, without ``type`` (a task's sets its target).
    """

    robot: str
    scenario: Mapping[str, Any]


class Kernel(NamedTuple):
    """A registry entry.

    Attributes:
        name: The C++ kernel's name.
        example: How the contract tests build an instance.
        jacobian: What a task's Jacobian is (:data:`Jacobian`).
    """

    name: str
    example: Example
    jacobian: Jacobian = "derivative"


class RowLabels(NamedTuple):
    """A limit's labels in the binding report, as its Python rows carry them: one per equality
    row, and one per label its inequality rows draw from, each in its kernel's order."""

    equalities: tuple[str, ...] = ()
    inequalities: tuple[str, ...] = ()


_CHANGES = itertools.count(1)
changes = 0
"""Changes whenever a task's cost, gain, priority or ``lm_damping`` is set (after its new
``kernel_tuning()``) or a task's or limit's ``kernel_settings()`` may have changed: a compiled
plan looks at its tasks' tunings and its items' settings only when this differs from what it
saw. Each change writes a number never written before (so a change in another thread is never
lost: any write makes it differ); a module's number, since setting a class's attribute would
cost every class its attribute caches."""


def changed() -> None:
    """Count a change in :data:`changes`."""
    global changes
    changes = next(_CHANGES)


Value = TypeVar("Value")


class Setting(Generic[Value]):
    """A class attribute that makes an instance attribute of the same name a kernel setting:
    assigning it counts in :data:`changes`; reading it is a plain attribute's read (the
    descriptor has no ``__get__``, so the instance's own value is found first)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self._name = name

    def __set__(self, instance: object, value: Value) -> None:
        instance.__dict__[self._name] = value
        changed()

    if TYPE_CHECKING:

        @overload
        def __get__(self, instance: None, owner: type) -> Setting[Value]: ...
        @overload
        def __get__(self, instance: object, owner: type) -> Value: ...
        def __get__(self, instance: object, owner: type) -> Value | Setting[Value]: ...


NO_TARGET = read_only(np.zeros(0))
"""The ``kernel_target()`` of a task that takes no target."""

KERNELS: dict[type, Kernel] = {}
"""Every registered class, with its entry."""

Registered = TypeVar("Registered", bound=type)


def compiled_kernel(
    name: str, *, example: Example, jacobian: Jacobian = "derivative"
) -> Callable[[Registered], Registered]:
    """Register the decorated class as running in the C++ kernel ``name``.

    Raises:
        ValueError: if the class or the name is registered already.
    """

    def register(cls: Registered) -> Registered:
        taken = [other for other, kernel in KERNELS.items() if kernel.name == name]
        if cls in KERNELS or taken:
            raise ValueError(f"kernel {name!r} or class {cls.__name__} is registered already")
        KERNELS[cls] = Kernel(name, example, jacobian)
        return cls

    return register
