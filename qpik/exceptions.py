"""Every error qpik raises: :class:`QpikError` and one subclass per kind of failure."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class QpikError(Exception):
    """Root of all errors raised by qpik."""


class InvalidFrame(QpikError):
    """A frame name or kind the model does not have."""

    def __init__(
        self, name: str, kind: str, valid: Iterable[str], kinds: str | None = None
    ) -> None:
        names = sorted(valid)
        shown = ", ".join(repr(n) for n in names) if names else "none"
        plural = kinds or ("bodies" if kind == "body" else f"{kind}s")
        super().__init__(f"the model has no {kind} named {name!r}; its {plural} are: {shown}")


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


class UnknownKeyframe(QpikError):
    """A keyframe name the model does not have."""


class InvalidConfiguration(QpikError):
    """A configuration ``q`` that is no point of the model's manifold, such as a zero quaternion."""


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


class InvalidMotion(QpikError):
    """A motion file or array that is no valid motion (a truncated or malformed file, a NaN or
    zero quaternion, a missing joint, arrays of the wrong shape); the message names the file and
    what is wrong."""


class InvalidMapping(QpikError):
    """A retargeting mapping that cannot be used: unknown keys, missing fields, or a robot body
    or human body that the model or the motion lacks; the message names the file and the fix."""


class MissingDependency(QpikError):
    """An optional package that a feature needs is not installed; the message names the extra."""


class ChunkFailed(QpikError):
    """A chunk of distributed work failed (:mod:`qpik.distributed`); the message names each
    failed chunk with its items and error."""


class InvalidOutput(QpikError):
    """An output file whose format is not supported or whose folder is missing or read-only."""


class RenderingUnavailable(QpikError):
    """No OpenGL backend for offscreen rendering, or no display for the interactive viewer."""


class ConcurrentUse(QpikError):
    """A step, solve, track, integration or update of a configuration entered while another
    such call on the same configuration runs in another thread (a compiled one, or the Python
    path's step, ``integrate`` or ``update``): one configuration belongs to one thread at a
    time (each thread steps its own)."""


class QpikWarning(UserWarning):
    """Root of the warnings qpik gives: something looks wrong, but the call can go on."""


class IgnoredEnvironment(QpikWarning):
    """An environment variable qpik reads (``MUJOCO_GL``) holds a value that cannot work; qpik
    goes on without it, and the message says which values would."""


class OutsideJointRange(QpikWarning):
    """A configuration starts outside the range of some joints; the message names them.

    A :class:`qpik.JointPositionLimit` then lets each such joint move back toward its range,
    never further out, and a solve may take longer from there.
    """
