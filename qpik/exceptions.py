"""Every error qpik raises: :class:`QpikError` and one subclass per kind of failure."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class QpikError(Exception):
    """Root of all errors raised by qpik."""


class InvalidFrame(QpikError):
    """A frame name or kind the model does not have."""

    def __init__(self, name: str, kind: str, valid: Iterable[str]) -> None:
        names = sorted(valid)
        shown = ", ".join(repr(n) for n in names) if names else "none"
        super().__init__(f"the model has no {kind} named {name!r}; its {kind}s are: {shown}")


class InvalidJoint(QpikError):
    """A joint name the model does not have, or a joint of the wrong type."""


class UnknownRobot(QpikError):
    """A robot that is neither bundled nor a readable MJCF or URDF file."""


class InvalidShape(QpikError):
    """An array argument of the wrong shape."""


class NonFiniteValue(QpikError):
    """An argument holding NaN or infinity."""


class InvalidParameter(QpikError):
    """A scalar or choice outside its valid range: a cost, gain, damping, dt, method or solver."""


class InvalidTarget(QpikError):
    """A target that is missing or not a valid pose."""


class MissingLimits(QpikError):
    """A limit asked for data the model does not carry and the caller did not give."""


class ScenarioError(QpikError):
    """A scenario file that cannot be read or does not describe a valid run."""


class CompiledCoreUnavailable(QpikError):
    """qpik's compiled core cannot be used here: it failed to import, or it was built against
    another MuJoCo. The message says why and how to reinstall."""


class NoSolutionFound(QpikError):
    """The QP backend (or the closed-form DLS solve) returned no solution.

    Attributes:
        problem: The :class:`qpik.Problem` that was sent to the backend.
        solver: Name of the backend, or of the method.
        status: What the backend reported.
    """

    def __init__(self, problem: Any, solver: str, status: str) -> None:
        super().__init__(f"{solver!r} found no solution (status: {status})")
        self.problem = problem
        self.solver = solver
        self.status = status
