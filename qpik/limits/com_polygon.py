"""ComPolygonLimit: keep the centre of mass's ground projection inside a convex polygon."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.readonly import read_only
from .._util.validate import finite_array, positive
from .._util.validate import gain as validate_gain
from ..configuration import Configuration, FrameKind, quiet_configuration
from ..exceptions import InvalidParameter
from ..kernels import Example, KernelValue, RowLabels, compiled_kernel
from .limit import Inequality, Limit, integrated


@compiled_kernel(
    "com_polygon",
    example=Example(
        "humanoid",
        {"feet": ["left_foot", "right_foot"], "margin": 0.02, "gain": 0.8, "max_step": 0.004},
    ),
)  # fmt: skip
class ComPolygonLimit(Limit):
    r"""Keep the centre of mass's ground projection inside a convex polygon shrunk by ``margin``.

    The polygon is the convex hull of ``polygon``'s points ``(m, 2)`` [m] in the world's
    :math:`xy` plane, or of the ``feet``: each box geom's eight corners, and the position of
    any other frame, taken once, at the model's starting configuration (its "home" keyframe if
    it has one, else ``qpos0``); the polygon stays fixed after. With :math:`n_i` the outward
    unit normal of edge :math:`i` and :math:`b_i` its offset less the margin (the shrunk
    polygon is :math:`n_i^\top x \le b_i`), :math:`c` the CoM's :math:`xy` and :math:`J_c` its
    two rows of ``mj_jacSubtreeCom``, each edge gives one row, which lets a step close at most
    a fraction :math:`g` of the gap to the shrunk edge and, outside it, brings the CoM back by
    up to :math:`s` [m] a step (the restoring row of :class:`CollisionAvoidanceLimit`):

    .. math::

        n_i^\top J_c\, \Delta q \le \max\left(g\,(b_i - n_i^\top c),\ -s\right).

    The rows are exact to first order only; the second-order drift of a step along an edge is
    taken back by the next step's row instead of accumulating, as it would with a row clipped
    at 0 (0.4 mm a step, 152 mm after a 1.2 m pull of the humanoid's hand).

    Args:
        model: The MuJoCo model.
        polygon: Points ``(m, 2)`` [m], ``m >= 3`` not on one line, whose convex hull is the
            polygon; or None, to take it from ``feet``.
        feet: Frame names (with ``polygon`` None) whose hull is the polygon.
        kind: The feet's kind, "body", "site" or "geom".
        margin: How far inside the polygon the CoM must stay [m], >= 0, less than the radius of
            the polygon's largest inscribed circle.
        gain: Fraction :math:`g \in (0, 1]` of the gap to an edge a step may close.
        max_step: :math:`s` [m], > 0: how far a step outside brings the CoM back.

    Raises:
        InvalidFrame: for a foot the model does not have; it lists those it has.
        InvalidParameter: for both or neither of polygon and feet, a degenerate polygon, or a
            margin, gain or step out of range.
        InvalidShape, NonFiniteValue: for a polygon not ``(m, 2)`` or not finite.
    """

    scenario_type = "com_polygon"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "polygon": list,
        "feet": list,
        "kind": str,
        "margin": float,
        "gain": float,
        "max_step": float,
    }

    def __init__(
        self,
        model: mujoco.MjModel,
        polygon: npt.ArrayLike | None = None,
        feet: Sequence[str] = (),
        kind: FrameKind = "geom",
        margin: float = 0.0,
        gain: float = 1.0,
        max_step: float = 0.005,
    ) -> None:
        super().__init__(model)
        if polygon is not None:
            rows = len(polygon) if isinstance(polygon, Sequence | np.ndarray) else 1
            points = finite_array(polygon, "polygon", (rows, 2))
            if feet:
                raise InvalidParameter(f"give polygon or feet, not both; got feet {feet!r}")
        elif feet and not isinstance(feet, str):
            points = _foot_points(model, tuple(feet), kind)
        else:
            raise InvalidParameter(f"give polygon (m, 2) or feet (frame names), got {feet!r}")
        from scipy.optimize import linprog  # here, not at import: scipy.optimize costs ~0.4 s
        from scipy.spatial import ConvexHull, QhullError

        try:
            hull = ConvexHull(points)
        except (QhullError, ValueError) as error:
            raise InvalidParameter(
                f"polygon needs at least 3 points not on one line, got {points.tolist()}"
            ) from error
        normals, offsets = hull.equations[:, :2], -hull.equations[:, 2]
        self._margin = positive(margin, "margin", allow_zero=True)
        inscribed = linprog(
            [0.0, 0.0, -1.0],
            A_ub=np.column_stack([normals, np.ones(len(offsets))]),
            b_ub=offsets,
            bounds=[(None, None), (None, None), (0.0, None)],
        )
        radius = float(-inscribed.fun)
        if not self._margin < radius:
            raise InvalidParameter(
                f"margin must be less than {radius:.6g} [m], the radius of the polygon's largest "
                f"inscribed circle, got {self._margin}"
            )
        self._gain = validate_gain(gain)
        self._max_step = positive(max_step, "max_step")
        self._polygon = read_only(points[hull.vertices])
        self._normals = read_only(np.ascontiguousarray(normals))
        self._offsets = read_only(offsets - self._margin)
        self._labels = tuple(f"com edge {i}" for i in range(len(offsets)))

    @property
    def polygon(self) -> np.ndarray:
        """The polygon's corners ``(n, 2)`` [m], counter-clockwise, before the margin
        (read-only)."""
        return self._polygon

    @property
    def margin(self) -> float:
        """How far inside the polygon the CoM must stay [m], read-only."""
        return self._margin

    @property
    def gain(self) -> float:
        """The gain in (0, 1], read-only."""
        return self._gain

    @property
    def max_step(self) -> float:
        """The most a step outside brings the CoM back [m], read-only."""
        return self._max_step

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        return {
            "normals": self._normals.ravel(),
            "offsets": self._offsets,
            "gain": self._gain,
            "max_step": self._max_step,
        }

    def kernel_labels(self) -> RowLabels:
        return RowLabels(inequalities=self._labels)

    def inequality(self, config: Configuration, dt: float) -> Inequality:
        jacobian = np.empty((3, config.model.nv))
        mujoco.mj_jacSubtreeCom(config.model, config.data, jacobian, 0)
        gaps = self._offsets - self._normals @ config.data.subtree_com[0, :2]
        vector = np.maximum(self._gain * gaps, -self._max_step)
        return Inequality(self._normals @ jacobian[:2], vector, self._labels)

    def outside(self, config: Configuration) -> float:
        r"""How far the CoM's projection lies outside the shrunk polygon [m],
        :math:`\max_i (n_i^\top c - b_i)`: negative inside (less the distance to the nearest
        edge), and outside the distance to the nearest edge's line, which is the distance to the
        polygon but near a corner (there it is less)."""
        return float(np.max(self._normals @ config.data.subtree_com[0, :2] - self._offsets))

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        r"""``com polygon [m]``: :meth:`outside` at the configuration after the step,
        :math:`q \oplus \Delta q`, or 0 inside."""
        after = integrated(self.model, q, dq)
        return {"com polygon [m]": max(0.0, self.outside(quiet_configuration(self.model, after)))}


def _foot_points(model: mujoco.MjModel, feet: tuple[str, ...], kind: FrameKind) -> np.ndarray:
    """The feet's points in the world's xy [m] at the model's start: a box geom's 8 corners,
    any other frame's position."""
    config = quiet_configuration(model)
    points = []
    for foot in feet:
        frame = config.frame(foot, kind)
        index = frame.id
        position = np.asarray(frame.position)
        if kind == "geom" and model.geom_type[index] == mujoco.mjtGeom.mjGEOM_BOX:
            corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
            rotation = np.asarray(frame.rotation).reshape(3, 3)
            points.extend(position + (corners * model.geom_size[index]) @ rotation.T)
        else:
            points.append(position)
    return np.array(points)[:, :2]
