"""DiffDriveBase: a differential-drive base rolls without lateral slip, its wheels within speed."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import read_only
from .._util.validate import finite_array, positive
from ..configuration import Configuration
from ..exceptions import MissingLimits
from ..kernels import Example, KernelValue, RowLabels, Setting, compiled_kernel
from ..mobile.planar_base import planar_base_joints
from .limit import Equality, Inequality, Limit

WHEEL_RADIUS = "wheel_radius"
"""A model carries its wheel radius [m] as ``<custom><numeric name="wheel_radius">``."""

TRACK_WIDTH = "track_width"
"""A model carries the distance between its wheels [m] as ``<numeric name="track_width">``."""


NO_SLIP = ("no slip",)
"""The label of the no-slip equality row."""
WHEELS = ("left wheel forward", "right wheel forward", "left wheel back", "right wheel back")
"""The labels of the four wheel-speed inequality rows, in their order."""


class BaseVelocity(NamedTuple):
    r"""A step of the base as velocities in the base's own frame, at its heading before the step.

    Attributes:
        forward: :math:`v`, along the heading [m/s].
        lateral: Across the heading, to the left [m/s]; 0 when the base does not slip.
        yaw_rate: :math:`\omega` [rad/s], counter-clockwise.
    """

    forward: float
    lateral: float
    yaw_rate: float


class WheelSpeeds(NamedTuple):
    r"""Angular speeds of the wheels [rad/s], positive when they roll the base forward.

    Attributes:
        left: :math:`(v - \omega b / 2) / r`.
        right: :math:`(v + \omega b / 2) / r`.
    """

    left: float
    right: float


@compiled_kernel("diff_drive", example=Example("diffdrive_arm", {"max_wheel_speed": 2.0}))
class DiffDriveBase(Limit):
    r"""A differential-drive base: it moves only along its heading, with bounded wheel speeds.

    The base is two slide joints ``x``, ``y`` along the world axes and a hinge ``yaw`` about the
    world z axis below them, at the top of the kinematic tree; its heading :math:`\theta` is the
    ``yaw`` coordinate, and it drives along :math:`(\cos\theta, \sin\theta)`. No lateral slip is
    the equality

    .. math::

        -\sin\theta\, \Delta x + \cos\theta\, \Delta y = 0.

    With ``max_wheel_speed`` :math:`\dot\phi_{max}` given, each wheel's speed is bounded too:
    with :math:`v = (\cos\theta\, \Delta x + \sin\theta\, \Delta y) / dt` and
    :math:`\omega = \Delta\theta / dt`,

    .. math::

        \frac{|v \pm \omega b / 2|}{r} \le \dot\phi_{max}
        \iff \pm\left(\cos\theta\, \Delta x + \sin\theta\, \Delta y
            \pm' \tfrac{b}{2} \Delta\theta\right) \le r\, \dot\phi_{max}\, dt,

    four inequality rows (both signs, both wheels). :math:`\Delta q = 0` satisfies every row, so
    this limit never makes the QP infeasible.

    ``wheel_radius``, ``track_width`` and ``max_wheel_speed`` may be changed between steps (a
    compiled plan is rebuilt); the rest is read-only.

    Args:
        model: The MuJoCo model.
        x: Name of the slide joint along the world x axis.
        y: Name of the slide joint along the world y axis.
        yaw: Name of the hinge about the world z axis.
        wheel_radius: :math:`r` [m], > 0; None reads the model's ``<numeric name="wheel_radius">``
            if it has one.
        track_width: :math:`b`, the distance between the wheels [m], > 0; None reads the model's
            ``<numeric name="track_width">`` if it has one.
        max_wheel_speed: :math:`\dot\phi_{max}` [rad/s], >= 0; None adds no wheel-speed rows.

    Raises:
        InvalidJoint: if a joint is missing, of the wrong type, along the wrong axis, or not at
            the top of the tree above the others.
        InvalidParameter: if a wheel parameter is not a number or not > 0 (``max_wheel_speed``
            >= 0).
        NonFiniteValue: if a wheel parameter is NaN or infinite.
        MissingLimits: if ``max_wheel_speed`` is given but the radius or track width is neither
            given nor carried by the model.
    """

    scenario_type = "diff_drive"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "x": str,
        "y": str,
        "yaw": str,
        "wheel_radius": float,
        "track_width": float,
        "max_wheel_speed": float,
    }

    wheel_radius = Setting[float | None]()
    track_width = Setting[float | None]()
    max_wheel_speed = Setting[float | None]()

    def __init__(
        self,
        model: mujoco.MjModel,
        x: str = "base_x",
        y: str = "base_y",
        yaw: str = "base_yaw",
        wheel_radius: float | None = None,
        track_width: float | None = None,
        max_wheel_speed: float | None = None,
    ) -> None:
        super().__init__(model)
        self._nq, self._nv = model.nq, model.nv
        base = planar_base_joints(model, x, y, yaw)
        self._joints = read_only(base.joints)
        self._dofs = read_only(base.dofs)
        self._yaw_qpos = int(base.qpos[2])
        self.wheel_radius = _wheel_parameter(model, wheel_radius, WHEEL_RADIUS)
        self.track_width = _wheel_parameter(model, track_width, TRACK_WIDTH)
        self.max_wheel_speed = (
            None
            if max_wheel_speed is None
            else positive(max_wheel_speed, "max_wheel_speed", allow_zero=True)
        )
        if self.max_wheel_speed is not None:
            self._wheel_data()  # the wheel-speed rows need the radius and the track width

    @property
    def joints(self) -> np.ndarray:
        """The joints ``x, y, yaw`` ``(3,)``, read-only."""
        return self._joints

    @property
    def dofs(self) -> np.ndarray:
        """The tangent indices of ``x, y, yaw`` ``(3,)``, read-only."""
        return self._dofs

    def heading(self, q: npt.ArrayLike) -> float:
        r"""The base's heading :math:`\theta` [rad] in the configuration ``q`` ``(nq,)``."""
        return float(finite_array(q, "q", (self._nq,))[self._yaw_qpos])

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        """``max_wheel_speed`` -1 for none (no wheel-speed rows)."""
        speed = self.max_wheel_speed
        radius, track = self._wheel_data() if speed is not None else (0.0, 0.0)
        return {
            "dofs": self.dofs,
            "yaw_qpos": self._yaw_qpos,
            "wheel_radius": radius,
            "track_width": track,
            "max_wheel_speed": -1.0 if speed is None else speed,
        }

    def kernel_labels(self) -> RowLabels:
        return RowLabels(NO_SLIP, WHEELS if self.max_wheel_speed is not None else ())

    def kernel_settings(self) -> tuple[object, ...]:
        return self.wheel_radius, self.track_width, self.max_wheel_speed

    def equality(self, config: Configuration, dt: float) -> Equality:
        theta = config.data.qpos[self._yaw_qpos]
        matrix = np.zeros((1, self._nv))
        matrix[0, self.dofs[:2]] = -np.sin(theta), np.cos(theta)
        return Equality(matrix, np.zeros(1), NO_SLIP)

    def inequality(self, config: Configuration, dt: float) -> Inequality | None:
        if self.max_wheel_speed is None:
            return None
        radius, track = self._wheel_data()
        theta = config.data.qpos[self._yaw_qpos]
        wheels = np.array(
            [[np.cos(theta), np.sin(theta), side * track / 2.0] for side in (-1.0, 1.0)]
        )
        matrix = np.zeros((4, self._nv))
        matrix[:, self.dofs] = np.vstack([wheels, -wheels])
        return Inequality(matrix, np.full(4, radius * self.max_wheel_speed * dt), WHEELS)

    def velocity(self, q: npt.ArrayLike, dq: npt.ArrayLike, dt: float) -> BaseVelocity:
        r"""The base's velocity in the step ``dq`` ``(nv,)`` from ``q`` ``(nq,)`` over ``dt`` [s].

        .. math::

            v = \frac{\cos\theta\, \Delta x + \sin\theta\, \Delta y}{dt},\quad
            v_{lateral} = \frac{-\sin\theta\, \Delta x + \cos\theta\, \Delta y}{dt},\quad
            \omega = \frac{\Delta\theta}{dt},

        with :math:`\theta` the heading in ``q``.
        """
        theta = self.heading(q)
        dx, dy, dtheta = finite_array(dq, "dq", (self._nv,))[self.dofs]
        dt = positive(dt, "dt")
        cos, sin = np.cos(theta), np.sin(theta)
        return BaseVelocity(
            forward=float(cos * dx + sin * dy) / dt,
            lateral=float(-sin * dx + cos * dy) / dt,
            yaw_rate=float(dtheta) / dt,
        )

    def wheel_speeds(self, q: npt.ArrayLike, dq: npt.ArrayLike, dt: float) -> WheelSpeeds:
        r"""The wheels' speeds [rad/s] during the step ``dq`` ``(nv,)`` from ``q`` over ``dt`` [s].

        :math:`(v \mp \omega b / 2) / r` for the left and right wheel, with :math:`v, \omega`
        from :meth:`velocity`.

        Raises:
            MissingLimits: if the wheel radius or track width is neither given nor in the model.
        """
        radius, track = self._wheel_data()
        velocity = self.velocity(q, dq, dt)
        turn = velocity.yaw_rate * track / 2.0
        return WheelSpeeds(
            left=(velocity.forward - turn) / radius, right=(velocity.forward + turn) / radius
        )

    def slip(self, q: npt.ArrayLike, dq: npt.ArrayLike) -> float:
        r"""How far the step ``dq`` ``(nv,)`` from ``q`` ``(nq,)`` moves the base sideways [m]:
        :math:`|-\sin\theta\, \Delta x + \cos\theta\, \Delta y|`."""
        return abs(self.velocity(q, dq, 1.0).lateral)

    def wheel_speed_violation(self, q: npt.ArrayLike, dq: npt.ArrayLike, dt: float) -> float:
        """How far a wheel's speed in the step ``dq`` from ``q`` over ``dt`` [s] passes
        ``max_wheel_speed`` [rad/s], or 0 (always 0 without ``max_wheel_speed``)."""
        if self.max_wheel_speed is None:
            return 0.0
        fastest = max(abs(speed) for speed in self.wheel_speeds(q, dq, dt))
        return max(fastest - self.max_wheel_speed, 0.0)

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        """``slip [m]``: the step's sideways move (:meth:`slip`); ``wheel excess [rad/s]``: how
        far a wheel passes ``max_wheel_speed`` (:meth:`wheel_speed_violation`)."""
        return {
            "slip [m]": self.slip(q, dq),
            "wheel excess [rad/s]": self.wheel_speed_violation(q, dq, dt),
        }

    def _wheel_data(self) -> tuple[float, float]:
        if self.wheel_radius is None or self.track_width is None:
            missing = [
                name
                for name, value in (
                    (WHEEL_RADIUS, self.wheel_radius),
                    (TRACK_WIDTH, self.track_width),
                )
                if value is None
            ]
            raise MissingLimits(
                f"wheel speeds need the {' and '.join(missing)}: pass them to DiffDriveBase or "
                f'carry them in the model as <custom><numeric name="..." data="..."/>'
            )
        return self.wheel_radius, self.track_width


def _wheel_parameter(model: mujoco.MjModel, value: float | None, name: str) -> float | None:
    if value is not None:
        return positive(value, name)
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if index < 0:
        return None
    return positive(float(model.numeric_data[model.numeric_adr[index]]), f"the model's {name}")
