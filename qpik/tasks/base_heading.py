"""BaseHeadingTask: turn a mobile base by the polar bearing-and-heading feedback law."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np

from .._util.readonly import read_only
from .._util.validate import finite_array, positive, scalar
from .._util.validate import gain as validate_gain
from ..configuration import Configuration
from ..exceptions import InvalidParameter, InvalidTarget
from ..kernels import Example, KernelValue, changed, compiled_kernel
from ..mobile.planar_base import planar_base_joints
from ..mobile.polar import PolarCoordinates, polar_coordinates
from .task import Task


@compiled_kernel(
    "base_heading",
    example=Example("diffdrive_arm", {"goal": [1.0, 0.5, 0.3], "cost": 2.0, "blend_radius": 0.3}),
    jacobian="partial",
)
class BaseHeadingTask(Task):
    r"""Turn a planar base by the polar feedback law :math:`\omega\,dt = p_2 \alpha + p_3 \eta`.

    This is the heading half of the classic polar-coordinate controller of a unicycle
    (Siegwart and Nourbakhsh, *Introduction to Autonomous Mobile Robots*, 2004, section 3.6:
    :math:`v = k_\rho \rho`, :math:`\omega = k_\alpha \alpha + k_\beta \beta`), written on the
    bearing :math:`\alpha` and the heading error :math:`\eta = \alpha + \beta`.

    :math:`\rho, \alpha, \beta, \eta` are the goal's distance, bearing, approach and heading error
    seen from the base (:class:`qpik.polar.PolarCoordinates`); the bearing is taken from the
    base's back when the goal lies behind it, so that the base turns its back to such a goal and
    backs up to it. The error is one row, an angle [rad]:

    .. math::

        e = \begin{cases} \bar e = \alpha + \dfrac{p_3}{p_2 + p_3} \beta & \rho \ge R \\
            \eta & \rho < R, \end{cases}

    asked for with the task's gain :math:`g = p_2 + p_3`. Beyond the blend radius :math:`R` a
    step turns the base by :math:`g \bar e = (p_2 + p_3)\alpha + p_3 \beta`, which is
    :math:`p_2 \alpha + p_3 \eta` with :math:`\eta = \alpha + \beta`; :math:`\beta` is wrapped
    instead of :math:`\eta` because it does not change as the base turns, so that wrapping adds
    no jump that turning alone could reach. Within :math:`R` the base turns on the spot to the
    goal heading, by :math:`(p_2 + p_3) \eta` per step, while its position task drives it along
    its heading toward the goal.

    Two jumps remain. Where the goal's bearing crosses :math:`\pm\pi/2` the law switches
    between driving forward and backing up: :math:`\alpha` jumps by :math:`\mp\pi` and
    :math:`\beta` by :math:`\pm\pi` either way (its wrap decides), so with
    :math:`c = p_3 / (p_2 + p_3) = k_\beta / k_\alpha`, :math:`\bar e` jumps by
    :math:`-\pi(1 - c)` or :math:`-\pi(1 + c)`; for :math:`-k_\beta \le k_\alpha` neither
    turns the base back across the switch, so a step loop does not chatter there (with
    :math:`-k_\beta > k_\alpha` the second does, and while the turn is held back the base
    turns back and forth across it, the goal abeam). At :math:`R` the error jumps from
    :math:`\bar e` to :math:`\eta`, but the base crosses :math:`R` once: its step along the
    heading is what its position task asks, scaled by a factor in :math:`[0, 1]` (the damping,
    and limits that allow a step backward as far as forward: speed limits, wheel speeds, no
    slip), a fraction of the goal's distance along the heading, so while only that task moves
    the base, :math:`\rho` never grows.

    No fade of the bearing inside :math:`R` can stand in for that jump. The position task asks
    nothing when the goal is abeam (:math:`\alpha = \pm\pi/2`), so there the base rests wherever
    the error is 0. A fade :math:`e = \alpha + m(\rho)\beta` from :math:`m = c < 0` at :math:`R`
    to the heading error's :math:`m = 1` passes radii with :math:`1/2 \le m < 1`, whose abeam
    rests are attracting (the linearised loop's determinant is :math:`k_\rho k_\alpha m > 0`)
    and hold the heading :math:`\tfrac{\pi}{2}(1/m - 1)` off, up to 90 degrees, for ever; the
    base reaches them when it comes to :math:`R` off head-on. With the heading error alone, the
    only rests inside :math:`R` are at the goal heading; beyond it abeam rests are saddles
    (:math:`m = c < 0`), so the base enters :math:`R`, turns to the goal heading and parks
    within :math:`R` of the goal, whatever limit binds.

    The gains are per step: the law's rates [1/s] times the timestep [s], since a step asks for
    a displacement over ``dt``, not a velocity. In the textbook form
    :math:`\omega = k_\alpha \alpha + k_\beta \beta`, :math:`k_\alpha = (p_2 + p_3) / dt` and
    :math:`k_\beta = p_3 / dt`; its local stability conditions ask :math:`k_\beta < 0` (a
    negative ``heading_gain``) and :math:`k_\alpha > k_\rho`, the position task's rate, and the
    forward-and-back switch asks :math:`-k_\beta \le k_\alpha` (above). With
    :math:`k_\alpha > 3 k_\rho` and :math:`-k_\beta > k_\alpha - 2 k_\rho` both roots of the
    linearised loop's :math:`\lambda^2 + (k_\alpha - k_\rho)\lambda - k_\rho k_\beta` lie left of
    :math:`-k_\rho`: bearing and approach settle faster than the distance, the base arrives
    head-on with almost nothing left to turn, and it parks much closer than :math:`R`. A limit
    that holds the turn back on the way (the yaw speed, the wheel speeds) slows the bearing and
    approach but not the distance, so the base may arrive off head-on; it then parks at the
    goal heading, up to :math:`R` from the goal. The defaults are :math:`k_\alpha = 5`,
    :math:`k_\beta = -4` [1/s] at ``dt = 0.01`` s, for a base position task of gain 0.01
    (:math:`k_\rho = 1`).

    The Jacobian is the unit row of ``yaw``: the derivative of :math:`-e` along :math:`\theta`
    (:math:`\alpha` and :math:`\eta` fall by what the base turns, :math:`\beta` stays), and
    nothing on :math:`x, y`. The law sets the turn rate; moving the base is its position task's
    job. The error also depends on :math:`x, y` through the bearing, but a Jacobian
    that says so lets the QP cut the error by moving the base instead of turning it: when the
    yaw speed binds, it drives the base along its heading to straighten the bearing, away from a
    goal behind it or beside it, before it backs up (the seed's law never does: its :math:`v`
    comes from the distance alone). With the yaw row alone, the step turns the base as far as
    the limits allow and its position task moves it along the heading toward the goal, as the
    polar controller does.

    The base's position is not this task's: drive it with a :class:`PoseTask` on the base body
    with ``orientation_cost=0``, whose gain is the law's :math:`p_1 dt` (:math:`k_\rho\,dt`),
    and keep the base from slipping sideways with :class:`DiffDriveBase`.

    Args:
        model: The MuJoCo model.
        x: Name of the base's slide joint along the world x axis.
        y: Name of the base's slide joint along the world y axis.
        yaw: Name of the base's hinge about the world z axis.
        cost: Weight of the error [1/rad], a scalar >= 0.
        bearing_gain: :math:`p_2` per step, > 0.
        heading_gain: :math:`p_3` per step, with :math:`p_2 + p_3 \in (0, 1]`.
        blend_radius: :math:`R` [m], > 0: within it the task asks for the goal heading alone.
        priority: Level of the task, an int >= 0, 0 the highest.

    Raises:
        InvalidJoint: if the joints are missing or not a planar base (see :class:`DiffDriveBase`).
        InvalidParameter: for a cost that is not a scalar >= 0, a bearing gain <= 0, gains whose
            sum is outside (0, 1], or a blend radius <= 0.
    """

    scenario_type = "base_heading"
    _scalar_cost = "the task has one row"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "x": str,
        "y": str,
        "yaw": str,
        "cost": float,
        "bearing_gain": float,
        "heading_gain": float,
        "blend_radius": float,
        "priority": int,
        "goal": list,
        "heading": float,
    }

    @classmethod
    def from_scenario(
        cls, options: Mapping[str, Any], model: mujoco.MjModel, config: Configuration
    ) -> BaseHeadingTask:
        """Scenario keys: the constructor's, and either ``goal`` ``[x, y, theta]`` or
        ``heading``."""
        if ("goal" in options) == ("heading" in options):
            raise InvalidParameter("(base_heading) needs either 'goal' [x, y, theta] or 'heading'")
        task = cls(model, **{k: v for k, v in options.items() if k not in ("goal", "heading")})
        if "goal" in options:
            task.set_goal(*finite_array(options["goal"], "goal", (3,)))
        else:
            task.set_heading(options["heading"])
        return task

    def __init__(
        self,
        model: mujoco.MjModel,
        x: str = "base_x",
        y: str = "base_y",
        yaw: str = "base_yaw",
        cost: float = 1.0,
        bearing_gain: float = 0.09,
        heading_gain: float = -0.04,
        blend_radius: float = 0.01,
        priority: int = 0,
    ) -> None:
        self._bearing_gain = positive(bearing_gain, "bearing_gain")
        self._heading_gain = scalar(heading_gain, "heading_gain")
        total = validate_gain(self.bearing_gain + self.heading_gain, "bearing_gain + heading_gain")
        super().__init__(cost, total, 1, priority=priority)
        self._blend_radius = positive(blend_radius, "blend_radius")
        base = planar_base_joints(model, x, y, yaw)
        self._model = model
        self._dofs = read_only(base.dofs)
        self._qpos = read_only(base.qpos)
        self._yaw_row = np.zeros((1, model.nv))
        self._yaw_row[0, self.dofs[2]] = 1.0
        self._goal_vector: np.ndarray | None = None
        self._heading_only = False

    @property
    def dofs(self) -> np.ndarray:
        """The tangent indices of ``x, y, yaw`` ``(3,)``, read-only."""
        return self._dofs

    @property
    def qpos(self) -> np.ndarray:
        """The ``qpos`` indices of ``x, y, yaw`` ``(3,)``, read-only."""
        return self._qpos

    @property
    def heading_only(self) -> bool:
        """Whether the goal is a plain heading (:meth:`set_heading`), read-only: set by
        :meth:`set_goal` and :meth:`set_heading`."""
        return self._heading_only

    def _set_gain(self, gain: float) -> None:
        """The gain is ``bearing_gain + heading_gain``: a new one scales both, keeping the
        law's blend :math:`p_3 / p_2` (a compiled plan is rebuilt)."""
        scale = gain / self._gain
        self._bearing_gain *= scale
        self._heading_gain *= scale
        super()._set_gain(gain)

    @property
    def bearing_gain(self) -> float:
        """:math:`p_2` per step, read-only (setting :attr:`gain` scales it)."""
        return self._bearing_gain

    @property
    def heading_gain(self) -> float:
        """:math:`p_3` per step, read-only (setting :attr:`gain` scales it)."""
        return self._heading_gain

    @property
    def blend_radius(self) -> float:
        """:math:`R` [m], read-only."""
        return self._blend_radius

    @property
    def goal(self) -> np.ndarray | None:
        """The goal ``[x, y, theta]`` (a copy), None until set; change it with :meth:`set_goal`
        or :meth:`set_heading`."""
        return None if self._goal_vector is None else self._goal_vector.copy()

    def set_goal(self, x: float, y: float, theta: float) -> None:
        """Set the goal position ``x, y`` [m] and heading ``theta`` [rad] of the base."""
        self._goal_vector = read_only(finite_array([x, y, theta], "goal", (3,)))
        if self._heading_only:  # a kernel setting
            self._heading_only = False
            changed()

    def set_heading(self, theta: float) -> None:
        r"""Set a plain heading ``theta`` [rad]: turn the base to it wherever it stands.

        The goal then moves with the base (:math:`\rho = 0`), so the error is the heading
        error :math:`\eta` alone, asked for with the gain :math:`p_2 + p_3`.
        """
        self._goal_vector = read_only(finite_array([0.0, 0.0, theta], "heading", (3,)))
        if not self._heading_only:  # a kernel setting
            self._heading_only = True
            changed()

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {
            "dofs": self.dofs,
            "qpos": self.qpos,
            "cost": float(self.cost[0]),
            "bearing_gain": self.bearing_gain,
            "heading_gain": self.heading_gain,
            "blend_radius": self.blend_radius,
            "heading_only": self.heading_only,
        }

    def kernel_target(self) -> np.ndarray | None:
        """The goal ``[x, y, theta]``; whether it is a plain heading is a setting."""
        return self._goal_vector

    def kernel_settings(self) -> tuple[object, ...]:
        return (self.heading_only, self.bearing_gain, self.heading_gain)

    def polar(self, config: Configuration) -> PolarCoordinates:
        """The goal's distance, bearing, approach and heading error seen from the base."""
        pose = config.data.qpos[self.qpos]
        goal = self._goal()
        if self.heading_only:
            goal = np.array([pose[0], pose[1], goal[2]])
        return polar_coordinates(pose, goal)

    def goal_error(self, config: Configuration) -> tuple[float, float]:
        """``(0, |η|)``: the heading error [rad] counts as an orientation error; the base's
        position is its pose task's goal. ``(0, 0)`` at cost 0, which leaves the heading free."""
        heading = abs(self.polar(config).heading_error)
        return 0.0, (heading if len(self._rows) else 0.0)

    def error(self, config: Configuration) -> np.ndarray:
        polar = self.polar(config)
        if polar.distance < self.blend_radius:
            return np.array([polar.heading_error])
        return np.array([self._far(polar)])

    def jacobian(self, config: Configuration) -> np.ndarray:
        return self._yaw_row.copy()

    def _goal(self) -> np.ndarray:
        if self._goal_vector is None:
            raise InvalidTarget("BaseHeadingTask has no goal: call set_goal")
        return self._goal_vector

    def _far(self, polar: PolarCoordinates) -> float:
        return polar.bearing + self.heading_gain / self.gain * polar.approach
