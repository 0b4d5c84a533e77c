"""CollisionAvoidanceLimit: keep pairs of geoms at least a minimum distance apart."""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, NamedTuple

import mujoco
import numpy as np

from .._util.validate import gain as validate_gain
from .._util.validate import positive, scalar
from ..configuration import Configuration, quiet_configuration
from ..exceptions import InvalidFrame, InvalidParameter
from ..kernels import Example, KernelValue, RowLabels, Setting, compiled_kernel
from .limit import Inequality, Limit, integrated

GeomGroup = Sequence[str | Mapping[str, int]] | Mapping[str, int]
"""Geom names, body names standing for all geoms of the body's subtree, and ``{"group": k}``
standing for every geom of MuJoCo geom group ``k``; a lone ``{"group": k}`` may stand for the
list."""

PairRule = str | tuple[GeomGroup, GeomGroup]
"""``"self"``, or ``(geoms_a, geoms_b)``: every geom of one group against every geom of the
other."""


@compiled_kernel(
    "collision_avoidance",
    example=Example(
        "humanoid",
        {"pairs": [[["left_hand", "left_forearm"], ["head", "chest"]], [["right_foot"], ["floor"]]],
         "minimum_distance": 0.02, "detection_distance": 2.0},
    ),
)  # fmt: skip
class CollisionAvoidanceLimit(Limit):
    r"""Keep every geom of one group at least ``minimum_distance`` from every geom of another.

    For each pair of geoms :math:`(a, b)` closer than ``detection_distance``, with :math:`d`
    their signed distance, :math:`p_a, p_b` their closest points (``mj_geomDistance``) and
    :math:`n` the unit normal from :math:`a` to :math:`b`, the distance after a step is to first
    order :math:`d + n^\top (J_b(p_b) - J_a(p_a))\,\Delta q`, where :math:`J_x(p)` is the world
    Jacobian of the point :math:`p` fixed to geom :math:`x`'s body (``mj_jac``). Each such pair
    gives one distance row, which lets a step close at most a fraction :math:`g` of the gap to
    the margin, and below the margin asks the pair to separate again (at most :math:`s` a step):

    .. math::

        -n^\top \left(J_b(p_b) - J_a(p_a)\right) \Delta q
            \le \max\left(g\,(d - d_{min}),\ -s\right),

    and six step rows, which bound the pair's relative motion per world axis while it is near:

    .. math::

        \left|\left(J_b(p_b) - J_a(p_a)\right) \Delta q\right| \le s, \qquad
        \rho \left|\left(J^\omega_b - J^\omega_a\right) \Delta q\right| \le s,

    with :math:`J^\omega` the bodies' angular Jacobians and :math:`\rho` the sum of the two
    geoms' bounding radii, so that no surface point of one geom moves much more than :math:`s`
    relative to the other.

    Why both. The distance row is exact to first order only: a step that slides a capsule along
    a sphere or turns it loses a second-order :math:`\ell \propto \|\Delta q\|^2` of distance
    that the row does not see (1 cm per step for the humanoid's hand on its head at 0.1 rad per
    joint and step). A row clipped to :math:`\le 0` below the margin, as usual, never gives that
    loss back, so it accumulates step after step: mink's limit, which clips, let the humanoid's
    hand up to 8 cm into its head or chest (``benchmarks/collision_margin.py``). Here the row pulls
    the pair back to the margin, and the step rows keep each step's loss small near contact
    whatever the joints' speed limits: the same pulls held a 2 cm margin to 0.67 mm or better
    (``docs/whole-body.md``). The default :math:`g = 1` holds best: a smaller gain approaches
    more gently but also restores more slowly, and the loss, not the approach, sets the worst
    distance (0.36 mm below the margin at :math:`g = 0.5` where :math:`g = 1` gave 0.18 mm).

    Against a plane. A plane's distance to a sphere, capsule or box is the least over a few of
    its points of the point's height above the plane less its radius: the sphere's centre, the
    capsule's two end centres, the box's eight corners (radius 0). Where two of them are nearly
    as low (a capsule lying flat), the closest points jump from one to the other, and a row at
    the lowest alone lets the other sink as it tilts: the humanoid's hand, held 5 cm off the
    floor, sank 6.3 mm below the margin. So each of those points whose distance is below
    ``detection_distance`` gets its own distance row, labelled ``"a–b point k"`` (plain
    ``"a–b"`` for a sphere), with :math:`p_a, p_b` the point and its foot on the plane and
    :math:`n` the plane's normal; the step rows are the closest point's. The same pull then
    holds the margin to 1e-12. Other shapes get the one closest pair of points.

    Below the margin the distance row's right-hand side is negative, so :math:`\Delta q = 0`
    breaks it: the QP can be infeasible when two pairs below their margins push a geom in
    opposite directions. Pairs farther than ``detection_distance`` get no rows, so it must
    exceed how far two geoms can approach in one step (bound that with a
    :class:`JointVelocityLimit`). Pairs whose geoms share a body, or sit on a body and its
    parent other than the world (links that meet at a joint), or on bodies fixed to each other
    (``body_weldid``: no step moves them apart), are left out. Capsules and spheres suit it best:
    between boxes the closest points jump from corner to corner.

    Pairs by rule. ``pairs`` is ``"self"`` or a list of rules, each ``"self"`` or
    ``(geoms_a, geoms_b)``; a group lists geom names, body names (a body stands for every geom of
    its subtree: ``"torso"`` for the torso, arms and head) and ``{"group": k}`` (every geom of
    MuJoCo geom group ``k``), or is one ``{"group": k}``: ``[("left_hand", "torso")]`` is wrong
    (a group is a list), ``[(["left_hand"], ["torso"]), ({"group": 2}, {"group": 3})]`` is
    right. ``"self"`` is every pair of the model's geoms but those of the world body itself (the
    floor, the scenery: pair them by name), less the pairs above, and with ``filter_contacts``
    only those MuJoCo would let collide, ``(contype_a & conaffinity_b) or
    (contype_b & conaffinity_a)``. Pairs follow the rules' order, each pair once;
    :attr:`geom_pairs` and :attr:`labels` list them.

    ``minimum_distance``, ``detection_distance`` and ``max_step`` may be changed between steps
    (a compiled plan is rebuilt); the rest is read-only.

    Args:
        model: The MuJoCo model.
        pairs: ``"self"`` or ``["self" | (geoms_a, geoms_b), ...]``, each group a list of geom
            names, body names (a body stands for its subtree's geoms; a geom's name wins where a
            body has the same name) and ``{"group": k}``, or one ``{"group": k}``.
        minimum_distance: The margin :math:`d_{min}` [m] to keep between the geoms of a pair.
        detection_distance: Distance [m] below which a pair gets rows, > ``minimum_distance``.
        gain: Fraction :math:`g \in (0, 1]` of the gap to the margin a step may close.
        max_step: :math:`s` [m], > 0: how far a near pair may move relative to each other in
            one step, per axis.
        filter_contacts: Whether ``"self"`` keeps only the pairs whose contype and conaffinity
            let them collide (pairs named by group are kept whatever their contype).

    Raises:
        InvalidFrame: if a name is neither a geom nor a body with geoms; it lists the valid ones.
        InvalidParameter: if a rule is malformed, a geom group has no geom, the rules make no
            pair, or a distance or gain is invalid.
    """

    scenario_type = "collision_avoidance"
    scenario_keys: ClassVar[Mapping[str, Any]] = {
        "pairs": (str, list),
        "minimum_distance": float,
        "detection_distance": float,
        "gain": float,
        "max_step": float,
        "filter_contacts": bool,
    }

    minimum_distance = Setting[float]()
    detection_distance = Setting[float]()
    max_step = Setting[float]()

    def __init__(
        self,
        model: mujoco.MjModel,
        pairs: str | Sequence[PairRule],
        minimum_distance: float = 0.005,
        detection_distance: float = 0.05,
        gain: float = 1.0,
        max_step: float = 0.005,
        filter_contacts: bool = True,
    ) -> None:
        super().__init__(model)
        self._gain = validate_gain(gain)
        self.minimum_distance = scalar(minimum_distance, "minimum_distance")
        self.detection_distance = scalar(detection_distance, "detection_distance")
        self.max_step = positive(max_step, "max_step")
        if self.detection_distance <= max(self.minimum_distance, 0.0):
            raise InvalidParameter(
                f"detection_distance must be > 0 and > minimum_distance "
                f"({self.minimum_distance}), got {self.detection_distance}"
            )
        self._geom_pairs = tuple(_geom_pairs(model, pairs, filter_contacts))
        self._labels = tuple(
            f"{_geom_name(model, a)}–{_geom_name(model, b)}" for a, b in self.geom_pairs
        )
        ids = np.array(self.geom_pairs, dtype=int).reshape(-1, 2)
        self._geoms_a, self._geoms_b = ids[:, 0], ids[:, 1]
        self._bodies_a = model.geom_bodyid[self._geoms_a]
        self._bodies_b = model.geom_bodyid[self._geoms_b]
        radii = model.geom_rbound
        self._bounded = (radii[self._geoms_a] > 0) & (radii[self._geoms_b] > 0)
        self._radii = radii[self._geoms_a] + radii[self._geoms_b]
        self._planes, self._points, self._point_radii = _plane_pairs(model, self.geom_pairs)
        self._row_labels = tuple(
            (
                *(label if len(points) < 2 else f"{label} point {k}" for k in range(len(points))),
                *(f"{label} step {s}{axis}" for s in "+-" for axis in _AXES),
            )
            for label, points in zip(self.labels, self._points, strict=True)
        )

    @property
    def gain(self) -> float:
        """The gain in (0, 1], read-only: make a new limit to change it."""
        return self._gain

    @property
    def geom_pairs(self) -> tuple[tuple[int, int], ...]:
        """The pairs of geom indices kept apart, read-only: make a new limit to change them."""
        return self._geom_pairs

    @property
    def labels(self) -> tuple[str, ...]:
        """Each pair's label, ``"GEOM_A–GEOM_B"``, in the order of :attr:`geom_pairs`."""
        return self._labels

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        """Per pair: its geoms and their bodies (``geoms``, 4 each), whether both are
        ``bounded``, the sum of their bounding ``radii``, which one is a plane (``planes``),
        and the other's ``points`` (``counts`` of them, 3 values each) and ``point_radii``."""
        geoms = np.stack([self._geoms_a, self._geoms_b, self._bodies_a, self._bodies_b], 1)
        return {
            "geoms": geoms.reshape(-1),
            "bounded": self._bounded.astype(int),
            "radii": self._radii,
            "planes": self._planes,
            "counts": [len(points) for points in self._points],
            "points": np.concatenate(self._points).reshape(-1),
            "point_radii": self._point_radii,
            "minimum_distance": self.minimum_distance,
            "detection_distance": self.detection_distance,
            "gain": self.gain,
            "max_step": self.max_step,
        }

    def kernel_labels(self) -> RowLabels:
        """Each pair's rows' labels: its points' distance rows, then its 12 step rows."""
        return RowLabels(inequalities=tuple(label for rows in self._row_labels for label in rows))

    def kernel_settings(self) -> tuple[object, ...]:
        return self.minimum_distance, self.detection_distance, self.max_step

    def inequality(self, config: Configuration, dt: float) -> Inequality | None:
        model, data = config.model, config.data
        blocks: list[np.ndarray] = []
        vectors: list[np.ndarray] = []
        labels: list[str] = []
        step = self.max_step
        for pair in self._candidates(data):
            near = [c for c in self._contacts(data, pair) if c.distance < self.detection_distance]
            if not near:
                continue
            closest = min(near, key=lambda contact: contact.distance)  # the first of ties
            names = self._row_labels[pair]
            for contact in near:
                # each call its own scratch: threads may share the limit
                jacobian_a, jacobian_b = np.empty((6, model.nv)), np.empty((6, model.nv))
                a, b = contact.fromto[:3], contact.fromto[3:]
                mujoco.mj_jac(model, data, jacobian_a[:3], jacobian_a[3:], a, self._bodies_a[pair])
                mujoco.mj_jac(model, data, jacobian_b[:3], jacobian_b[3:], b, self._bodies_b[pair])
                relative = jacobian_b - jacobian_a
                blocks.append(-(contact.normal @ relative[:3])[None])
                gap = max(self.gain * (contact.distance - self.minimum_distance), -step)
                vectors.append(np.array([gap]))
                labels.append(names[contact.point])
                if contact is closest:
                    moving = relative
            moving[3:] *= self._radii[pair]
            blocks += [moving, -moving]
            vectors.append(np.full(12, step))
            labels += names[-12:]
        if not blocks:
            return None
        return Inequality(np.concatenate(blocks), np.concatenate(vectors), tuple(labels))

    def distances(self, config: Configuration) -> np.ndarray:
        """Signed distance [m] of each of ``geom_pairs`` ``(n,)``, at most ``detection_distance``
        (a pair farther apart reads ``detection_distance``)."""
        model, data = config.model, config.data
        distances = np.full(len(self.geom_pairs), self.detection_distance)
        fromto = np.empty(6)
        for pair in self._candidates(data):
            geom_a, geom_b = self.geom_pairs[pair]
            distances[pair] = mujoco.mj_geomDistance(
                model, data, geom_a, geom_b, self.detection_distance, fromto
            )
        return distances

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        r"""``collision [m]``: how far the closest pair lies below ``minimum_distance`` at the
        configuration after the step, :math:`q \oplus \Delta q` (0 when every pair keeps it)."""
        after = integrated(self.model, q, dq)
        closest = float(self.distances(quiet_configuration(self.model, after)).min())
        return {"collision [m]": max(0.0, self.minimum_distance - closest)}

    def _candidates(self, data: mujoco.MjData) -> np.ndarray:
        """The pairs whose bounding spheres come within ``detection_distance`` (unbounded geoms,
        such as planes, always)."""
        centres = data.geom_xpos[self._geoms_a] - data.geom_xpos[self._geoms_b]
        near = np.linalg.norm(centres, axis=1) - self._radii < self.detection_distance
        return np.flatnonzero(near | ~self._bounded)

    def _contacts(self, data: mujoco.MjData, pair: int) -> list[_Contact]:
        """The points of a pair that get distance rows: the closest points
        (``mj_geomDistance``), or against a plane each of the other geom's points
        (:func:`_plane_points`), in their order."""
        geom_a, geom_b = self.geom_pairs[pair]
        side = self._planes[pair]
        if side < 0:
            fromto = np.empty(6)
            distance = mujoco.mj_geomDistance(
                self.model, data, geom_a, geom_b, self.detection_distance, fromto
            )
            return [_Contact(0, distance, fromto, self._normal(data, pair, distance, fromto))]
        plane, other = (geom_a, geom_b) if side == 0 else (geom_b, geom_a)
        up = data.geom_xmat[plane].reshape(3, 3)[:, 2]
        centres = data.geom_xpos[other] + self._points[pair] @ data.geom_xmat[other].reshape(3, 3).T
        heights = (centres - data.geom_xpos[plane]) @ up
        radius = self._point_radii[pair]
        on_other = centres - radius * up
        on_plane = centres - heights[:, None] * up
        normal = up if side == 0 else -up
        ends = (on_plane, on_other) if side == 0 else (on_other, on_plane)
        fromto = np.concatenate(ends, axis=1)
        return [
            _Contact(k, float(height - radius), fromto[k], normal)
            for k, height in enumerate(heights)
        ]

    def _normal(
        self, data: mujoco.MjData, pair: int, distance: float, fromto: np.ndarray
    ) -> np.ndarray:
        """Unit normal from geom a to geom b at the closest points ``fromto`` (between the geoms'
        centres where the points coincide)."""
        offset = fromto[3:] - fromto[:3]
        length = float(np.linalg.norm(offset))
        if length > 1e-12:
            return offset / length if distance >= 0.0 else -offset / length
        offset = data.geom_xpos[self._geoms_b[pair]] - data.geom_xpos[self._geoms_a[pair]]
        length = float(np.linalg.norm(offset))
        return offset / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])


_AXES = ("x", "y", "z", "rx", "ry", "rz")


class _Contact(NamedTuple):
    """A point of a pair that gets a distance row.

    Attributes:
        point: Its index among the pair's points (its row's label).
        distance: The signed distance [m].
        fromto: ``(6,)`` the nearest points on geom a, then on geom b, world frame.
        normal: ``(3,)`` the unit normal from geom a to geom b.
    """

    point: int
    distance: float
    fromto: np.ndarray
    normal: np.ndarray


def _plane_points(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, float]:
    """The points ``(k, 3)`` of a geom, in its frame, and their radius, whose heights above a
    plane, less the radius, are the distances of the geom's parts nearest the plane: a sphere's
    centre, a capsule's two end centres, a box's eight corners (radius 0). Its distance to the
    plane is the least of them; the rest are where it would touch next, as it tilts. None
    (``k = 0``) for other shapes."""
    size = model.geom_size[geom]
    kind = model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.zeros((1, 3)), float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return np.array([[0.0, 0.0, size[1]], [0.0, 0.0, -size[1]]]), float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return np.array(list(itertools.product(*((s, -s) for s in size)))), 0.0
    return np.zeros((0, 3)), 0.0


def _plane_pairs(
    model: mujoco.MjModel, pairs: Sequence[tuple[int, int]]
) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """For each pair: which geom is a plane (0 for a, 1 for b, -1 for neither or a shape
    without :func:`_plane_points`), the other geom's points and their radius."""
    sides, points, radii = [], [], []
    for pair in pairs:
        planes = model.geom_type[list(pair)] == mujoco.mjtGeom.mjGEOM_PLANE
        side, found, radius = -1, np.zeros((1, 3)), 0.0
        if planes.sum() == 1:
            plane = int(np.argmax(planes))
            other, other_radius = _plane_points(model, pair[1 - plane])
            if len(other):
                side, found, radius = plane, other, other_radius
        sides.append(side)
        points.append(found)
        radii.append(radius)
    return np.array(sides, dtype=int), points, np.array(radii)


def _geom_name(model: mujoco.MjModel, geom: int) -> str:
    return model.geom(geom).name or f"geom {geom}"


def _subtree_geoms(model: mujoco.MjModel, body: int) -> np.ndarray:
    """Geom indices of a body and its descendants (a body's parent precedes it)."""
    inside = np.zeros(model.nbody, dtype=bool)
    inside[body] = True
    for child in range(body + 1, model.nbody):
        inside[child] |= inside[model.body_parentid[child]]
    return np.flatnonzero(inside[model.geom_bodyid])


def _group_geoms(model: mujoco.MjModel, group: Any, where: str) -> list[int]:
    """Geom indices of a group of geom names, body names (their subtrees) and
    ``{"group": k}``."""
    if isinstance(group, Mapping):
        group = [group]
    if isinstance(group, str) or not isinstance(group, Sequence):
        raise InvalidParameter(
            f'{where} must be a list of geom or body names or {{"group": k}}, got {group!r}'
        )
    geoms: list[int] = []
    for name in group:
        if isinstance(name, Mapping):
            geoms.extend(_numbered_group(model, name, where))
            continue
        geom = (
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            if isinstance(name, str)
            else -1
        )
        if geom >= 0:
            geoms.append(geom)
            continue
        body = (
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            if isinstance(name, str)
            else -1
        )
        subtree = _subtree_geoms(model, body) if body >= 0 else np.zeros(0, dtype=int)
        if len(subtree):
            geoms.extend(int(g) for g in subtree)
            continue
        geom_names = (model.geom(g).name for g in range(model.ngeom))
        body_names = (
            model.body(b).name for b in range(model.nbody) if len(_subtree_geoms(model, b))
        )
        valid = {n for n in itertools.chain(geom_names, body_names) if n}
        raise InvalidFrame(str(name), "geom or body", valid, kinds="geoms and bodies with geoms")
    return geoms


def _numbered_group(model: mujoco.MjModel, rule: Mapping[str, Any], where: str) -> list[int]:
    """Geom indices of MuJoCo geom group ``rule["group"]``."""
    number = rule.get("group")
    groups = sorted({int(g) for g in model.geom_group})
    if set(rule) != {"group"} or isinstance(number, bool) or not isinstance(number, int):
        raise InvalidParameter(f'{where}: a geom group is {{"group": k}}, got {dict(rule)!r}')
    geoms = [int(g) for g in np.flatnonzero(model.geom_group == number)]
    if not geoms:
        raise InvalidParameter(f"{where}: no geom in group {number}; the model's groups: {groups}")
    return geoms


def _self_pairs(model: mujoco.MjModel, filter_contacts: bool) -> list[tuple[int, int]]:
    """Every pair of geoms not on the world body, those MuJoCo would let collide with
    ``filter_contacts``."""
    robot = np.flatnonzero(model.geom_bodyid != 0)
    contype, conaffinity = model.geom_contype, model.geom_conaffinity
    return [
        (int(a), int(b))
        for a, b in itertools.combinations(robot, 2)
        if not filter_contacts
        or (contype[a] & conaffinity[b]) != 0
        or (contype[b] & conaffinity[a]) != 0
    ]


def _separable(model: mujoco.MjModel, a: int, b: int) -> bool:
    """Whether a pair of geoms may be kept apart: not on one body or bodies fixed together, nor on
    a body and its parent other than the world."""
    body_a, body_b = model.geom_bodyid[a], model.geom_bodyid[b]
    adjacent = (body_b != 0 and model.body_parentid[body_a] == body_b) or (
        body_a != 0 and model.body_parentid[body_b] == body_a
    )
    return model.body_weldid[body_a] != model.body_weldid[body_b] and not adjacent


def _is_self(rule: Any) -> bool:
    return isinstance(rule, str) and rule == "self"


def _geom_pairs(
    model: mujoco.MjModel, pairs: str | Sequence[PairRule], filter_contacts: bool
) -> list[tuple[int, int]]:
    """The pairs of geoms the rules make, in order, each once, less those :func:`_separable`
    rejects."""
    rules = [pairs] if _is_self(pairs) else pairs
    if isinstance(rules, str) or not isinstance(rules, Sequence) or not rules:
        raise InvalidParameter(
            f'pairs must be "self" or a non-empty list of "self" and (geoms_a, geoms_b), '
            f"got {pairs!r}"
        )
    found: dict[tuple[int, int], None] = {}
    for i, rule in enumerate(rules):
        if _is_self(rule):
            candidates: Any = _self_pairs(model, filter_contacts)
        elif isinstance(rule, str) or not isinstance(rule, Sequence) or len(rule) != 2:
            raise InvalidParameter(f'pairs[{i}] must be "self" or (geoms_a, geoms_b), got {rule!r}')
        else:
            group_a = _group_geoms(model, rule[0], f"pairs[{i}][0]")
            group_b = _group_geoms(model, rule[1], f"pairs[{i}][1]")
            candidates = itertools.product(group_a, group_b)
        for a, b in candidates:
            if _separable(model, a, b) and (b, a) not in found:
                found[(a, b)] = None
    if not found:
        raise InvalidParameter(
            "pairs make no pair of geoms to keep apart (geoms of one body, of bodies fixed "
            "together, or of a body and its parent, are left out)"
        )
    return list(found)
