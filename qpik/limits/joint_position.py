"""JointPositionLimit: keep hinge, slide and ball joints inside their ranges."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np

from .._util.readonly import read_only
from .._util.validate import gain as validate_gain
from .._util.validate import positive
from ..configuration import Configuration
from ..exceptions import InvalidParameter
from ..joints import compact_index, scalar_joints
from ..kernels import Example, KernelValue, RowLabels, compiled_kernel
from .limit import Bounds, Inequality, Limit, integrated

BALL_AXIS_ANGLE = 1e-9
"""Below this rotation angle [rad] a ball joint's axis is undefined: its box alone holds it."""

BALL_SLIDE = 0.02
"""Near its limit a ball joint's step is at most this fraction :math:`s` of its largest angle
per degree of freedom, so that it can slide along the limit."""


@compiled_kernel("joint_position", example=Example("panda", {"gain": 0.5, "margin": 0.01}))
class JointPositionLimit(Limit):
    r"""Keep each limited hinge, slide and ball joint inside its range.

    A hinge or slide joint with range :math:`[q_{min}, q_{max}]` is bounded by

    .. math::

        \min(0,\ g (q_{min} + m - q)) \le \Delta q \le \max(0,\ g (q_{max} - m - q)),

    with the safety margin :math:`m`: inside the shrunk range this is
    :math:`g(q_{min} + m - q) \le \Delta q \le g(q_{max} - m - q)`; a joint outside it may
    move back in but not further out, so this limit alone never makes the QP infeasible.

    A ball joint's range is the largest rotation angle :math:`\theta_{max}` (MJCF
    ``range="0 30"``: at most 30°) of its quaternion :math:`\xi`, with rotation vector
    :math:`\phi = \log \xi`, angle :math:`\theta = \|\phi\|` and axis
    :math:`\hat\phi = \phi / \theta`. Its tangent displacement :math:`\delta` (``mj_integratePos``:
    :math:`\xi \gets \xi \exp(\delta)`) changes the angle by

    .. math::

        \theta(\xi \exp(\delta)) = \|\log(\exp(\phi)\exp(\delta))\|
        \approx \|\phi + J_r^{-1}(\phi)\,\delta\|
        \approx \theta + \hat\phi^\top J_r^{-1}(\phi)\, \delta = \theta + \hat\phi^\top \delta,

    exactly to first order, since :math:`\hat\phi^\top [\phi]_\times = 0`. With the distance
    :math:`d = \theta_{max} - m - \theta` to the (shrunk) limit, each ball joint gets a box on
    its three degrees of freedom,

    .. math::

        |\delta_i| \le b = \max\!\left(\frac{g\, d}{\sqrt3},\ s\,\theta_{max}\right),

    with :math:`s` = :data:`BALL_SLIDE`. Far from the limit (:math:`g d / \sqrt3 \ge s
    \theta_{max}`) the box alone holds it: the angle grows by at most :math:`\|\delta\| \le d`
    (the triangle inequality on SO(3)). Near the limit, and past it, inequality rows labelled
    by the joint's name add the linearized angle, held a thin band :math:`w` inside the limit
    and tilted into a cone across it:

    .. math::

        \hat\phi^\top \delta \pm \beta_t\, u_k^\top \delta \le \max(0,\ g (d - w)),
        \quad k = 1, 2, \qquad
        \beta_t = \beta \operatorname{clip}\!\left(\frac{w - d}{w}, 0, 1\right),

    .. math::

        \beta = \frac{\sqrt3\, s\, \rho}{1 - \sqrt3\, s}, \qquad
        w = 3 s^2 \rho\, \theta_{max}, \qquad
        \rho = \left(\frac{\theta_{max} / 2}{\sin(\theta_{max} / 2)}\right)^2,

    with :math:`u_1, u_2` orthonormal and normal to :math:`\hat\phi` (one row
    :math:`\hat\phi^\top \delta \le \max(0, g(d - w))` while :math:`\beta_t = 0`). The rows'
    mean is the linearized angle. A step across the limit grows the angle at second order, by
    at most :math:`\rho \|\delta_\perp\|^2 / 2\theta`; a joint sliding along its limit creeps
    into the band, where the tilt makes a sideways step move inward by :math:`\beta_t` times its
    size, and at the limit itself (:math:`\beta_t = \beta`) that outweighs the growth, so the
    angle does not pass :math:`\theta_{max} - m`. The price is a little friction: a joint held
    in the band stops where the sideways pull of the tasks no longer outweighs :math:`\beta_t`
    times the outward pull (a few tenths of a degree short of the best direction along the
    limit, for a 30° range). Below :data:`BALL_AXIS_ANGLE` the box alone holds the joint
    (since :math:`\sqrt3\, s < 1`). Ball joints whose largest angle is at least π are left free.

    Each scalar bound is moved an ulp or two toward zero, so that a step to it ends inside the
    range in floating point too (``q + (q_max - q)`` may round past ``q_max``).

    The ranges are read from ``model.jnt_range`` when the limit is made: after editing them,
    make a new limit.

    Args:
        model: The MuJoCo model; joints whose range is set (``limited``) are bounded.
        gain: Fraction of the distance to a bound allowed in one step, in (0, 1].
        margin: Safety margin :math:`m` [rad or m], >= 0, by which every range is shrunk at
            each end (a ball's largest angle at its one end).

    Raises:
        InvalidParameter: if the gain is not in (0, 1], or the margin is negative or leaves a
            range empty.
    """

    scenario_type = "joint_position"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"gain": float, "margin": float}

    def __init__(self, model: mujoco.MjModel, gain: float = 1.0, margin: float = 0.0) -> None:
        super().__init__(model)
        self._gain = validate_gain(gain)
        self._margin = positive(margin, "margin", allow_zero=True)
        joints = [j for j in scalar_joints(model) if model.jnt_limited[j]]
        self._joints = read_only(np.array(joints, dtype=int))
        self._qpos = compact_index(model.jnt_qposadr[self.joints])
        scalar_dofs = model.jnt_dofadr[self.joints]
        self._low = model.jnt_range[self.joints, 0].copy()
        self._high = model.jnt_range[self.joints, 1].copy()
        balls = [
            j
            for j in range(model.njnt)
            if int(model.jnt_type[j]) == mujoco.mjtJoint.mjJNT_BALL
            and model.jnt_limited[j]
            and max(model.jnt_range[j]) < math.pi
        ]
        self._ball_joints = read_only(np.array(balls, dtype=int))
        self._ball_qpos = [int(model.jnt_qposadr[j]) for j in balls]
        self._ball_dofs = [int(model.jnt_dofadr[j]) for j in balls]
        self._ball_max = np.array([max(model.jnt_range[j]) for j in balls])
        self._ball_labels = tuple(model.joint(j).name or f"ball {j}" for j in balls)
        slide = math.sqrt(3.0) * BALL_SLIDE
        half = self._ball_max / 2.0
        stretch = (half / np.sin(half)) ** 2
        self._ball_tilt = slide * stretch / (1.0 - slide)
        self._ball_band = slide * slide * stretch * self._ball_max
        self._check_margin(model)
        self._dofs = compact_index(
            np.concatenate([scalar_dofs, *(np.arange(d, d + 3) for d in self._ball_dofs)]).astype(
                int
            )
        )

    def _check_margin(self, model: mujoco.MjModel) -> None:
        margin = self._margin
        widths = [(self._high[i] - self._low[i], j) for i, j in enumerate(self.joints)]
        widths += [(2.0 * self._ball_max[i], j) for i, j in enumerate(self.ball_joints)]
        for width, joint in widths:
            if 2.0 * margin >= width:
                raise InvalidParameter(
                    f"margin {margin} leaves no range for joint {model.joint(joint).name!r} "
                    f"(range width {width:g}); the margin must be < {min(widths)[0] / 2:g}"
                )
        self._ends = np.stack([self._low + self._margin, self._high - self._margin])
        # The gain, and a shrink toward zero by at least one ulp: the rounded q_max - q can
        # exceed the exact difference by half an ulp, and q + (q_max - q) then round to one
        # ulp past q_max; x (1 - 2^-52) lies one or two ulps inside x, and q + it cannot.
        self._factor = self._gain * (1.0 - 2.0**-52)

    @property
    def joints(self) -> np.ndarray:
        """The limited hinge and slide joints, read-only."""
        return self._joints

    @property
    def ball_joints(self) -> np.ndarray:
        """The limited ball joints (largest angle below π), read-only."""
        return self._ball_joints

    @property
    def gain(self) -> float:
        """The gain in (0, 1], read-only: make a new limit to change it."""
        return self._gain

    @property
    def margin(self) -> float:
        """The safety margin [rad or m], read-only: make a new limit to change it."""
        return self._margin

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {
            "qpos": np.arange(model.nq)[self._qpos],
            "dofs": np.arange(model.nv)[self._dofs],
            "low": self._low + self.margin,
            "high": self._high - self.margin,
            "gain": self.gain,
            "ball_qpos": self._ball_qpos,
            "ball_dofs": self._ball_dofs,
            "ball_max": self._ball_max,
            "ball_tilt": self._ball_tilt,
            "ball_band": self._ball_band,
            "margin": self.margin,
            "slide": BALL_SLIDE,
            "axis_angle": BALL_AXIS_ANGLE,
        }

    def kernel_labels(self) -> RowLabels:
        """One label per limited ball joint, its name: each of its rows carries it."""
        return RowLabels(inequalities=self._ball_labels)

    def bounds(self, config: Configuration, dt: float) -> Bounds:
        q = config.data.qpos
        steps = self._ends - q[self._qpos]  # (2, n): to the low and high ends, less the margin
        steps *= self._factor
        lower, upper = steps
        np.minimum(lower, 0.0, out=lower)
        np.maximum(upper, 0.0, out=upper)
        if not self._ball_qpos:
            return Bounds(self._dofs, lower, upper)
        box = np.repeat(self._ball_box(q), 3)
        return Bounds(self._dofs, np.concatenate([lower, -box]), np.concatenate([upper, box]))

    def _ball_box(self, q: np.ndarray) -> np.ndarray:
        """The ball joints' box half-widths :math:`b` ``(n,)`` [rad] at ``q``."""
        distance = self._ball_max - self._margin - np.array(self._ball_angles(q))
        return np.maximum(self.gain * distance / math.sqrt(3.0), BALL_SLIDE * self._ball_max)

    def inequality(self, config: Configuration, dt: float) -> Inequality | None:
        if not self._ball_qpos:
            return None
        q = config.data.qpos
        nv = config.model.nv
        rows, vector, labels = [], [], []
        for i, (adr, dof) in enumerate(zip(self._ball_qpos, self._ball_dofs, strict=True)):
            phi = _rotation_vector(q[adr : adr + 4])
            angle = float(np.linalg.norm(phi))
            distance = self._ball_max[i] - self._margin - angle
            if angle < BALL_AXIS_ANGLE or (
                self.gain * distance / math.sqrt(3.0) >= BALL_SLIDE * self._ball_max[i]
            ):
                continue  # the box holds it
            axis = phi / angle
            band = self._ball_band[i]
            tilt = self._ball_tilt[i] * min(1.0, max(0.0, (band - distance) / band))
            normals = _normals(axis) if tilt > 0.0 else ()
            for normal in (*normals, *(-n for n in normals)) if normals else (np.zeros(3),):
                row = np.zeros(nv)
                row[dof : dof + 3] = axis + tilt * normal
                rows.append(row)
                vector.append(max(0.0, self.gain * (distance - band)))
                labels.append(self._ball_labels[i])
        if not rows:
            return None
        return Inequality(np.array(rows), np.array(vector), tuple(labels))

    def _ball_angles(self, q: np.ndarray) -> list[float]:
        return [float(np.linalg.norm(_rotation_vector(q[a : a + 4]))) for a in self._ball_qpos]

    def range_violation(self, q: np.ndarray) -> float:
        """How far ``q`` ``(nq,)`` lies outside the model's ranges [rad or m], margin not counted;
        0 inside. A ball joint counts by how far its rotation angle passes its largest angle."""
        values = q[self._qpos]
        outside = np.maximum(self._low - values, values - self._high)
        worst = float(np.max(outside, initial=0.0))
        for angle, largest in zip(self._ball_angles(q), self._ball_max, strict=True):
            worst = max(worst, angle - largest)
        return worst

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        """``range viol [rad]``: how far ``q`` ``(nq,)`` or the configuration after the step
        ``dq`` ``(nv,)`` lies outside the ranges [rad or m] (:meth:`range_violation`)."""
        after = integrated(self.model, q, dq)
        return {"range viol [rad]": max(self.range_violation(q), self.range_violation(after))}


def _normals(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors normal to the unit ``axis`` and to each other."""
    helper = np.zeros(3)
    helper[int(np.argmin(np.abs(axis)))] = 1.0
    first = np.cross(axis, helper)
    first /= np.linalg.norm(first)
    return first, np.cross(axis, first)


def _rotation_vector(quaternion: np.ndarray) -> np.ndarray:
    r""":math:`\log \xi` of a quaternion ``[w, x, y, z]`` (normalised first), norm at most π."""
    unit = quaternion / np.linalg.norm(quaternion)
    phi = np.empty(3)
    mujoco.mju_quat2Vel(phi, unit, 1.0)
    return phi
