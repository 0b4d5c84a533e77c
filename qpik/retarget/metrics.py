"""How good a retargeted motion is: keypoint errors, floor and self penetration, foot skating,
joint range and speed excess; and the source's foot contacts that the retargeter holds."""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence

import mujoco
import numpy as np

from ..configuration import quiet_configuration
from ..exceptions import InvalidParameter, MissingLimits
from ..joints import scalar_joints
from ..limits.collision_avoidance import CollisionAvoidanceLimit, PairRule
from ..limits.joint_velocity import JointVelocityLimit
from .mapping import Mapping
from .motion import Motion
from .quality import (
    CONTACT_HEIGHT,
    CONTACT_SPEED,
    FLOOR_TOLERANCE,
    SELF_TOLERANCE,
    SKATING_SPEED,
    Metrics,
)
from .robot_motion import RobotMotion

FOOT = re.compile(r"foot|ankle|toe|sole", re.IGNORECASE)
ARM = re.compile(r"shoulder|upper_?arm|clavicle", re.IGNORECASE)
LEG = re.compile(r"hip|thigh|upper_?leg", re.IGNORECASE)
TRUNK = re.compile(r"pelvis|torso|chest|waist|spine|trunk|abdomen|base", re.IGNORECASE)


def contacts(
    motion: Motion,
    feet: Sequence[str],
    *,
    height: float = CONTACT_HEIGHT,
    speed: float = CONTACT_SPEED,
    floor: float = 0.0,
) -> np.ndarray:
    """Which source feet touch the floor in which frames: ``(T, F)`` booleans.

    A foot keypoint is in contact where it is lower than ``height`` [m] above ``floor`` and its
    horizontal speed (central differences, ``np.gradient`` times fps) is below ``speed``
    [m/s]. Pass the motion in the robot's world (``mapping.scaled(motion)``, whose floor is at
    0), so the thresholds are the robot's.
    """
    for value, name in ((height, "height"), (speed, "speed")):
        if not (math.isfinite(value) and value > 0):
            raise InvalidParameter(f"{name} must be a positive number, got {value!r}")
    columns = [motion.index(name) for name in feet]
    points = motion.positions[:, columns]
    low = points[..., 2] - floor < height
    if motion.frames < 2:
        return low
    planar = np.linalg.norm(np.gradient(points[..., :2], axis=0), axis=-1) * motion.fps
    return low & (planar < speed)


def foot_entries(mapping: Mapping) -> list[tuple[str, str]]:
    """``(human body, robot body)`` of the mapping's feet: entries whose robot body is named like
    a foot (foot, ankle, toe, sole), from the last stage, each once."""
    pairs = [(e.human_body, e.robot_body) for e in mapping.tables[-1] if FOOT.search(e.robot_body)]
    return list(dict.fromkeys(pairs))


def self_collision_rules(model: mujoco.MjModel) -> list[PairRule]:
    """The arms against the torso and legs, as one :class:`qpik.CollisionAvoidanceLimit` pair
    rule of geom names: the geoms under the topmost bodies named like a shoulder or upper arm,
    against those under the topmost bodies named like a hip or thigh and those of the bodies
    named like a pelvis, torso, chest, waist, spine or trunk. Unnamed geoms are left out (give
    the rules yourself for them); the limit never pairs a body with its parent."""
    names = [model.body(b).name for b in range(model.nbody)]

    def under(pattern: re.Pattern[str]) -> np.ndarray:
        """Which bodies lie in the subtree of a topmost body whose name matches."""
        inside = np.zeros(model.nbody, dtype=bool)
        for body in range(1, model.nbody):  # a parent precedes its children
            inside[body] = inside[model.body_parentid[body]] or bool(pattern.search(names[body]))
        return inside

    arm, leg = under(ARM), under(LEG)
    trunk = np.array([bool(TRUNK.search(name)) for name in names]) & ~arm & ~leg
    trunk[0] = False

    def geoms(bodies: np.ndarray) -> list[str]:
        return [
            model.geom(g).name
            for g in range(model.ngeom)
            if model.geom(g).name and bodies[model.geom_bodyid[g]]
        ]

    arms, others = geoms(arm), geoms(leg | trunk)
    if not arms or not others:
        raise InvalidParameter(
            "the model's body names show no arms (shoulder, upper_arm) or no torso and legs "
            "(pelvis, torso, hip, thigh) with named geoms: give the self-collision pairs"
        )
    return [(arms, others)]


def metrics(
    robot_motion: RobotMotion,
    model: mujoco.MjModel,
    motion: Motion,
    mapping: Mapping,
    *,
    scaled: bool = False,
    floor: float = 0.0,
    feet: Sequence[tuple[str, str]] | None = None,
    contact: np.ndarray | None = None,
    self_pairs: Sequence[PairRule] | None = None,
    frames_per_second: float | None = None,
) -> Metrics:
    """Measure ``robot_motion`` of ``model`` against the source ``motion`` under ``mapping``.

    Args:
        robot_motion: The retargeted motion, frame for frame with ``motion``.
        model: The robot.
        motion: The source motion (scaled by ``mapping.scaled`` here unless ``scaled``).
        mapping: The mapping the targets come from.
        scaled: Whether ``motion`` is already ``mapping.scaled(...)``.
        floor: The robot's floor height [m].
        feet: ``(human body, robot body)`` pairs; by default :func:`foot_entries`.
        contact: ``(T, F)`` source contacts of ``feet``; by default :func:`contacts` of the
            scaled motion.
        self_pairs: Pair rules of :class:`qpik.CollisionAvoidanceLimit` for self-penetration;
            by default :func:`self_collision_rules`.
        frames_per_second: The retargeter's speed, carried into the result.

    Floor penetration is exact for every primitive (the lowest point of a sphere, capsule,
    cylinder, ellipsoid or box; :func:`geom_lowest_points`), from the bounding box for meshes.
    """
    source = motion if scaled else mapping.scaled(motion)
    if robot_motion.frames != source.frames:
        raise InvalidParameter(
            f"the robot motion has {robot_motion.frames} frames and the source {source.frames}"
        )
    mapping.check_model(model)
    entries = [entry for entry in mapping.tables[-1] if entry.position_weight > 0]
    stage = len(mapping.tables) - 1
    targets, _ = mapping.targets(source, stage)
    target_columns = [i for i, entry in enumerate(mapping.tables[-1]) if entry.position_weight > 0]
    bodies = [model.body(entry.robot_body).id for entry in entries]
    feet = list(feet) if feet is not None else foot_entries(mapping)
    foot_bodies = [model.body(robot).id for _, robot in feet]
    if contact is None:
        contact = contacts(source, [human for human, _ in feet], floor=floor)
    collisions = CollisionAvoidanceLimit(
        model,
        list(self_pairs) if self_pairs is not None else self_collision_rules(model),
        minimum_distance=0.0,
        detection_distance=0.05,
    )
    robot_geoms = np.flatnonzero(
        (model.geom_bodyid != 0) & (model.geom_type != int(mujoco.mjtGeom.mjGEOM_PLANE))
    )

    frames = robot_motion.frames
    body_positions = np.empty((frames, len(bodies), 3))
    foot_positions = np.empty((frames, len(foot_bodies), 3))
    lowest = np.empty(frames)
    closest = np.empty(frames)
    config = quiet_configuration(model, robot_motion.qpos[0])
    for t, q in enumerate(robot_motion.qpos):
        config.update(q)
        data = config.data
        body_positions[t] = data.xpos[bodies]
        foot_positions[t] = data.xpos[foot_bodies]
        lowest[t] = geom_lowest_points(model, data)[robot_geoms].min(initial=np.inf)
        closest[t] = collisions.distances(config).min(initial=np.inf)

    errors = np.linalg.norm(body_positions - targets[:, target_columns], axis=-1)
    depth = np.maximum(floor - lowest, 0.0)
    self_depth = np.maximum(-closest, 0.0)
    sole_speed = np.zeros((frames, len(foot_bodies)))
    if frames > 1:
        sole_speed = (
            np.linalg.norm(np.gradient(foot_positions[..., :2], axis=0), axis=-1) * robot_motion.fps
        )
    in_contact = sole_speed[contact]
    return Metrics(
        frames=frames,
        keypoint_errors={
            entry.robot_body: (float(errors[:, i].mean()), float(errors[:, i].max()))
            for i, entry in enumerate(entries)
        },
        position_error_mean=float(errors.mean()) if errors.size else 0.0,
        position_error_max=float(errors.max(initial=0.0)),
        floor_penetration=float(depth.max()),
        floor_frames=float(np.mean(depth > FLOOR_TOLERANCE)),
        foot_skating=float(in_contact.max(initial=0.0)),
        skating_frames=float(np.mean(in_contact > SKATING_SPEED)) if in_contact.size else 0.0,
        range_excess=range_excess(model, robot_motion.qpos),
        speed_excess=speed_excess(model, robot_motion.qpos, robot_motion.fps),
        self_penetration=float(self_depth.max()),
        self_frames=float(np.mean(self_depth > SELF_TOLERANCE)),
        frames_per_second=frames_per_second,
    )


def geom_lowest_points(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The world height [m] of each geom's lowest point ``(ngeom,)``, after ``mj_kinematics``.

    With ``c`` the centre, ``R`` the orientation (``a_i = R[2, i]``, the world height of local
    axis ``i``) and sizes ``s``: sphere ``c_z − s_0``; capsule ``c_z − |a_2| s_1 − s_0``;
    cylinder ``c_z − |a_2| s_1 − s_0 √(1 − a_2²)``; ellipsoid ``c_z − √Σ (a_i s_i)²``; box
    ``c_z − Σ |a_i| s_i``; a mesh or other shape its bounding box's lowest corner; a plane −∞.
    """
    axes = data.geom_xmat.reshape(-1, 3, 3)[:, 2, :]
    size = model.geom_size
    centre = data.geom_xpos[:, 2]
    kind = model.geom_type
    up = np.abs(axes[:, 2])
    across = np.sqrt(np.maximum(1 - up**2, 0.0))  # the axis's horizontal share, rounding clipped
    box_centre = centre + np.einsum("gi,gi->g", axes, model.geom_aabb[:, :3])
    lowest = box_centre - np.einsum("gi,gi->g", np.abs(axes), model.geom_aabb[:, 3:])
    geom = mujoco.mjtGeom
    shapes = {
        geom.mjGEOM_SPHERE: centre - size[:, 0],
        geom.mjGEOM_CAPSULE: centre - up * size[:, 1] - size[:, 0],
        geom.mjGEOM_CYLINDER: centre - up * size[:, 1] - size[:, 0] * across,
        geom.mjGEOM_ELLIPSOID: centre - np.sqrt(np.sum((axes * size) ** 2, axis=1)),
        geom.mjGEOM_BOX: centre - np.einsum("gi,gi->g", np.abs(axes), size),
        geom.mjGEOM_PLANE: np.full(len(kind), -np.inf),
    }
    for shape, value in shapes.items():
        lowest = np.where(kind == int(shape), value, lowest)
    return lowest


def range_excess(model: mujoco.MjModel, qpos: np.ndarray) -> float:
    """The farthest a limited hinge or slide joint goes outside its range over ``qpos`` ``(T,
    nq)`` [rad or m], or 0."""
    joints = [j for j in scalar_joints(model) if model.jnt_limited[j]]
    if not joints:
        return 0.0
    values = qpos[:, model.jnt_qposadr[joints]]
    low, high = model.jnt_range[joints, 0], model.jnt_range[joints, 1]
    return float(np.max(np.maximum(values - high, low - values), initial=0.0).clip(min=0.0))


def joint_speed_limit(model: mujoco.MjModel) -> JointVelocityLimit:
    """The model's ``max_velocity`` limits on its joints, free joints left out: a free joint is
    the floating base, which no motor drives, so its speed is the motion's, not the robot's.

    Raises:
        MissingLimits: if the model carries no velocity limits.
    """
    limit = JointVelocityLimit(model)
    speed = dict(zip(limit.dofs.tolist(), limit.max_velocity.tolist(), strict=True))
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    return JointVelocityLimit(
        model,
        {
            model.joint(joint).name: speed[int(model.jnt_dofadr[joint])]
            for joint in limit.joints
            if model.jnt_type[joint] != free
        },
    )


def speed_excess(model: mujoco.MjModel, qpos: np.ndarray, fps: float) -> float | None:
    """The most a joint's degree of freedom's speed between frames (``mj_differentiatePos``)
    passes the model's ``max_velocity`` limit [rad/s or m/s], or 0; None if the model carries
    none. Free joints are not measured (:func:`joint_speed_limit`)."""
    try:
        limit = joint_speed_limit(model)
    except MissingLimits:
        return None
    worst = 0.0
    velocity = np.empty(model.nv)
    for before, after in itertools.pairwise(qpos):
        mujoco.mj_differentiatePos(model, velocity, 1.0 / fps, before, after)
        worst = max(worst, float(np.max(np.abs(velocity[limit.dofs]) - limit.max_velocity)))
    return worst
