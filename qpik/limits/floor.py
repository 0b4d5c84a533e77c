"""FloorLimit: keep every geom of a robot above a ground plane."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np

from .._util.validate import gain as validate_gain
from .._util.validate import positive, scalar
from ..configuration import Configuration, quiet_configuration
from ..exceptions import InvalidParameter
from ..kernels import Example, KernelValue, RowLabels, Setting, compiled_kernel
from .collision_avoidance import GeomGroup, _geom_name, _group_geoms, _plane_points
from .limit import Inequality, Limit, integrated


@compiled_kernel(
    "floor",
    example=Example(
        "humanoid",
        {"height": 0.05, "margin": 0.002, "detection_distance": 2.0, "gain": 0.8,
         "max_step": 0.01},
    ),
)  # fmt: skip
class FloorLimit(Limit):
    r"""Keep every geom of the robot at least ``margin`` above the ground plane ``z = height``.

    Each geom is its points :math:`o_k` (in its frame) and their radius :math:`r`: a sphere's
    centre, a capsule's two end centres, a box's eight corners (radius 0), and for any other
    shape its centre with its bounding radius (``geom_rbound``, conservative). With
    :math:`x_k = x + R\,o_k` a point in the world, its clearance is
    :math:`d_k = x_{k,z} - r - h` and, with :math:`J_z(x_k)` the z row of the world Jacobian of
    the point fixed to the geom's body (``mj_jac``), a step changes it by
    :math:`J_z(x_k)\,\Delta q` to first order (the lowest point of a sphere about :math:`x_k`
    moves vertically as :math:`x_k` does). Each point closer than ``detection_distance`` gets one
    row, the restoring row of :class:`CollisionAvoidanceLimit` against a plane:

    .. math::

        -J_z(x_k)\, \Delta q \le \max\left(g\,(d_k - d_{min}),\ -s\right),

    which lets a step close at most a fraction :math:`g` of the gap to the margin
    :math:`d_{min}`, and below it lifts the point back, by at most :math:`s` a step. A row per
    point, not one at the lowest, so that a capsule lying flat or a sole tilting cannot sink at
    the point that is about to become the lowest. The row is exact to first order: a step that
    turns a geom loses a second-order :math:`\ell\,\theta^2/2` of clearance at a point
    :math:`\ell` from the joint for a turn :math:`\theta`, which the next step's row takes back;
    bound the turn per step with a :class:`JointVelocityLimit` and keep a margin above that loss
    (the humanoid's soles pressed into the floor at its speed limits stay above it to the
    figure in ``tests/test_floor.py``).

    Below the margin the row's right-hand side is negative, so :math:`\Delta q = 0` breaks it;
    a floating base can always rise, so the rows alone are feasible, but other hard rows that
    hold the robot down (an equality on a sunk foot) may not be. ``height``, ``margin``,
    ``detection_distance`` and ``max_step`` may be changed between steps (a compiled plan is
    rebuilt); the geoms are read-only.

    Args:
        model: The MuJoCo model.
        height: The ground plane's height :math:`h` [m] in the world.
        margin: :math:`d_{min}` [m], the clearance to keep.
        geoms: None for every geom not on the world body and not a plane; else geom names,
            body names (a body stands for its subtree's geoms) and ``{"group": k}``, by the
            rules of :class:`CollisionAvoidanceLimit`'s groups.
        detection_distance: Clearance [m] below which a point gets a row, > ``margin``; it must
            exceed how far a point can descend in one step.
        gain: Fraction :math:`g \in (0, 1]` of the gap to the margin a step may close.
        max_step: :math:`s` [m], > 0: how far a step below the margin lifts a point back.

    Raises:
        InvalidFrame: if a name is neither a geom nor a body with geoms; it lists the valid ones.
        InvalidParameter: if the geoms include a plane or none, or a distance or gain is invalid.
    """

    scenario_type = "floor"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "height": float,
        "margin": float,
        "geoms": list,
        "detection_distance": float,
        "gain": float,
        "max_step": float,
    }

    height = Setting[float]()
    margin = Setting[float]()
    detection_distance = Setting[float]()
    max_step = Setting[float]()

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        height: float = 0.0,
        margin: float = 0.0,
        geoms: GeomGroup | None = None,
        detection_distance: float = 0.1,
        gain: float = 1.0,
        max_step: float = 0.01,
    ) -> None:
        super().__init__(model)
        self.height = scalar(height, "height")
        self.margin = scalar(margin, "margin")
        self.detection_distance = scalar(detection_distance, "detection_distance")
        self.max_step = positive(max_step, "max_step")
        self._gain = validate_gain(gain)
        if self.detection_distance <= max(self.margin, 0.0):
            raise InvalidParameter(
                f"detection_distance must be > 0 and > margin ({self.margin}), "
                f"got {self.detection_distance}"
            )
        plane = mujoco.mjtGeom.mjGEOM_PLANE
        if geoms is None:
            found = np.flatnonzero((model.geom_bodyid != 0) & (model.geom_type != plane))
        else:
            found = np.array(list(dict.fromkeys(_group_geoms(model, geoms, "geoms"))), dtype=int)
            planes = [_geom_name(model, g) for g in found if model.geom_type[g] == plane]
            if planes:
                raise InvalidParameter(f"geoms must not include planes, got {planes}")
        if not len(found):
            raise InvalidParameter("FloorLimit found no geom to keep above the floor")
        self._geoms = tuple(int(g) for g in found)
        self._bodies = model.geom_bodyid[found]
        self._points, self._radii = [], []
        for geom in self._geoms:
            points, radius = _plane_points(model, geom)
            if not len(points):  # any other shape: its bounding sphere
                points, radius = np.zeros((1, 3)), float(model.geom_rbound[geom])
            self._points.append(points)
            self._radii.append(radius)
        self._labels = tuple(
            f"floor {_geom_name(model, g)}" + (f" point {k}" if len(points) > 1 else "")
            for g, points in zip(self._geoms, self._points, strict=True)
            for k in range(len(points))
        )

    @property
    def gain(self) -> float:
        """The gain in (0, 1], read-only: make a new limit to change it."""
        return self._gain

    @property
    def geoms(self) -> tuple[int, ...]:
        """The geom indices kept above the floor, read-only."""
        return self._geoms

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        """Per geom: its index and body (``geoms``, 2 each), its ``counts`` of points (3 values
        each in ``points``) and their ``radii``."""
        return {
            "geoms": np.stack([self._geoms, self._bodies], 1).reshape(-1),
            "counts": [len(points) for points in self._points],
            "points": np.concatenate(self._points).reshape(-1),
            "radii": self._radii,
            "height": self.height,
            "margin": self.margin,
            "detection_distance": self.detection_distance,
            "gain": self.gain,
            "max_step": self.max_step,
        }

    def kernel_labels(self) -> RowLabels:
        """One label per point: ``"floor GEOM point k"`` (``"floor GEOM"`` for one point)."""
        return RowLabels(inequalities=self._labels)

    def kernel_settings(self) -> tuple[object, ...]:
        return self.height, self.margin, self.detection_distance, self.max_step

    def clearances(self, config: Configuration) -> np.ndarray:
        """Each point's clearance :math:`d_k` [m] above the floor, in the order of the labels."""
        return self._world_points(config.data)[1]

    def inequality(self, config: Configuration, dt: float) -> Inequality | None:
        model, data = config.model, config.data
        centres, clearances = self._world_points(data)
        near = np.flatnonzero(clearances < self.detection_distance)
        if not len(near):
            return None
        bodies = np.repeat(self._bodies, [len(p) for p in self._points])
        matrix = np.empty((len(near), model.nv))
        jacobian = np.empty((3, model.nv))  # each call its own scratch: threads may share it
        for row, k in enumerate(near):
            mujoco.mj_jac(model, data, jacobian, None, centres[k], bodies[k])
            matrix[row] = -jacobian[2]
        gaps = np.maximum(self.gain * (clearances[near] - self.margin), -self.max_step)
        return Inequality(matrix, gaps, tuple(self._labels[k] for k in near))

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        r"""``floor [m]``: how far the lowest point lies below ``margin`` at the configuration
        after the step, :math:`q \oplus \Delta q` (0 when every point keeps it)."""
        after = integrated(self.model, q, dq)
        lowest = float(self.clearances(quiet_configuration(self.model, after)).min())
        return {"floor [m]": max(0.0, self.margin - lowest)}

    def _world_points(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Every point :math:`x_k` in the world ``(n, 3)`` and its clearance ``(n,)``."""
        centres = np.concatenate(
            [
                data.geom_xpos[g] + points @ data.geom_xmat[g].reshape(3, 3).T
                for g, points in zip(self._geoms, self._points, strict=True)
            ]
        )
        radii = np.repeat(self._radii, [len(p) for p in self._points])
        return centres, centres[:, 2] - radii - self.height
