"""Retargeter: a human motion onto a robot, frame by frame in the compiled core."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import mujoco
import numpy as np

from .._util.validate import count, positive
from ..configuration import Configuration
from ..exceptions import InvalidParameter
from ..limits.collision_avoidance import CollisionAvoidanceLimit
from ..limits.floor import FloorLimit
from ..limits.joint_position import JointPositionLimit
from ..limits.joint_velocity import JointVelocityLimit, Speed
from ..limits.limit import Limit
from ..solve import solve
from ..tasks.low_acceleration import LowAccelerationTask
from ..tasks.pose import PoseTask
from ..tasks.posture import PostureTask
from ..tasks.task import Task
from ..track import track
from . import quaternion
from .mapping import Mapping
from .metrics import (
    contacts,
    foot_entries,
    joint_speed_limit,
    metrics,
    self_collision_rules,
)
from .motion import Motion
from .quality import CONTACT_HEIGHT, CONTACT_SPEED
from .robot_motion import RobotMotion
from .shoulders import near_angles, shoulders

FIRST_FRAME_ITERS = 30
"""Steps of the first frame's solve per attempt (the first from the root's mapped pose, then
each restart)."""


STEP_TIME = 1.0 / 90.0
"""The default longest step [s] (:class:`Retargeter`): three steps a frame at 30 frames/s, two
at 60. Over the 20 bundled clips (30 frames/s) the mean keypoint error is 36.56, 36.31 and 36.27
mm at two, three and four steps a frame."""


FLOOR_SPEED = 10.0
"""The fastest [m/s] a robot point is taken to come down towards the floor (:class:`Retargeter`):
the floor's rows start ``floor_margin + FLOOR_SPEED * step_time`` above it. Over the 20 bundled
clips the fastest a geom came down in a step that ended within 20 mm of the floor was 5.5 m/s,
5.8 m/s with the feet's rest-pose offset in the mapping (``roll``'s left hand, 97 mm in a step
of 1/60 s)."""


STANCE_COST = 70.0
"""The stance task's default cost per horizontal axis [1/m] (:class:`Retargeter`)."""


SHOULDER_POSTURE = 1.0
"""The posture's default cost on a shoulder's hinges [1/rad] towards the source arm's angles
(:class:`Retargeter`): over the 20 bundled clips the mean keypoint error is 39.60, 36.83, 36.31,
36.30 and 38.03 mm at 0, 0.5, 1, 1.5 and 3."""


STANCE_SPEED = 0.1
"""The fastest [m/s] a stance target creeps towards its source foot (:class:`Retargeter`): a
third of the skating speed (:data:`qpik.retarget.quality.SKATING_SPEED`, 0.3 m/s), which leaves
the soft hold its own give. Over the 20 bundled clips the mean keypoint error is 37.09, 36.56,
36.31 and 36.18 mm at 0, 0.05, 0.1 and 0.15 m/s, with up to 0, 0, 0 and 1.1 % of a clip's
contact frames skating."""


class Retargeter:
    r"""Retarget human motions onto a robot: per frame compiled steps of pose tasks under hard
    limits.

    Each entry of the mapping's last table (its stage 2, GMR's final stage) is a
    :class:`qpik.PoseTask` on the robot body, with the entry's position and rotation weights as
    costs and as target the human body's pose after :meth:`Mapping.scaled`, offset as GMR does:
    :math:`R = R_h R_o`, :math:`p = p_h + R\, o` for the entry's rotation offset :math:`R_o` and
    position offset :math:`o`. Every frame is :math:`n = \lceil 1 / (f\, t_s) \rceil` steps of
    :math:`1 / (n f)` at the motion's rate :math:`f` and ``step_time`` :math:`t_s` (three steps
    a frame at 30 frames/s, two at 60), from the last frame's configuration, through
    :func:`qpik.track`: shorter steps lose less to the second order of the limits' first-order
    rows (:class:`qpik.FloorLimit`), under

    * the joint ranges (:class:`qpik.JointPositionLimit`) and the speed limits
      (:class:`qpik.JointVelocityLimit`: the model's on its joints, or ``max_velocity``), hard:
      no frame leaves a range or exceeds a speed (a clip faster than the robot's joints may go
      lags behind it). The free root is left unbounded by default
      (:func:`qpik.retarget.metrics.joint_speed_limit`): no motor drives the floating base, so
      its speed is what the motion asks (a run, a backflip), not a limit of the robot;
    * ``floor``: :class:`qpik.FloorLimit` at ``z = 0`` (the mapping puts the human's ground
      there), every geom above it. Its rows act on the points within
      ``floor_margin + floor_speed * step_time`` of it: a point farther away gets no row, and
      one that comes down faster than ``floor_speed`` would pass the margin in one step
      unchecked (at the FloorLimit's default of 0.1 m, ``roll``'s left hand, coming down at
      some 9 m/s from 103 mm, went 42 mm into the floor);
    * ``self_collision``: :class:`qpik.CollisionAvoidanceLimit` between the arms and the torso
      and legs (:func:`qpik.retarget.metrics.self_collision_rules`), ``collision_margin`` apart;
    * ``contacts``: while a human foot (the mapping's feet,
      :func:`qpik.retarget.metrics.foot_entries`) is in contact (:func:`qpik.retarget.contacts`:
      below ``contact_height`` [m] above the ground and slower than ``contact_speed`` [m/s]), its
      robot body is held where it touched down, through the frame after the contact ends (so
      that the sole is still on both sides of every contact frame, where a central difference
      measures its speed), its target creeping towards the foot's mapped target by at most
      ``stance_speed`` [m/s] (:func:`creep`: the source foot drifts up to 0.4 m/s in contact;
      the default 0.1 m/s, a third of the skating speed, follows it where it drifts slowly), by
      a horizontal position task (costs ``(1, 1, 0)`` in the world:
      sliding is horizontal; the height is left to the foot's mapped task and the floor, so a
      heel lifts as the source's does) of cost ``stance_cost`` per axis beside the mapped
      tasks (the feet's own cost 50 in the bundled mapping): a soft hold trades a little
      sliding against the mapped targets (over the 20 bundled clips, a mean keypoint error of
      36.31 mm at 70 against 36.52 mm strict, 36.23 mm at 50 and 36.14 mm at 30, with up to
      0, 0, 1.1 % and 16 % of a clip's contact frames skating). ``stance_cost=None`` puts
      it at a strict priority above every other task instead: the least-squares best the
      limits allow, so a stance the floor or a joint range cannot keep exactly is kept as
      nearly as they let it (where an equality would make the step infeasible), at a second
      QP per step;
    * ``smoothness``: a :class:`qpik.LowAccelerationTask` of that cost (0 for none);
    * ``posture``: a :class:`qpik.PostureTask` of that cost towards the model's home keyframe (the
      free root left out), with the mapped tasks (0 for none), but of cost ``shoulder_posture`` on
      each shoulder of three hinges (:func:`qpik.retarget.shoulders.shoulders`) whose body and
      parent the mapping orients, towards the source arm's own angles: those that turn the arm to
      its mapped orientation in its parent's mapped frame, on the branch nearer home
      (:meth:`posture_targets`). The mapped tasks leave solutions of equal cost (a shoulder of three
      hinges reaches one rotation as :math:`(p, r, y)` and :math:`(p \pm \pi, \pi - r, y \pm \pi)`)
      and local minima pinned at joint limits; without a pull the run keeps whichever it came by, so
      a run started at another frame settles elsewhere. Pulled towards home alone (at 0.3),
      ``spin``'s left shoulder went to :math:`r > \pi/2` and sat pinned at three joint limits for
      most of the clip, the hand 169 mm from its targets on average; towards the source's angles it
      keeps :math:`|r| < \pi/2` (64 mm). A pull towards the source's own angles leaves exact targets
      exact whichever hinge moves, where one towards home moves every pose off them: with the
      shoulders' pull the mean keypoint error over the 20 bundled clips is 36.3 mm at a home pull of
      0, 0.1, 0.3 and 0.6 alike, while a robot's own trajectory as the source is followed to 0.16,
      0.18, 0.8 and 2.7 mm (the issue asks < 1 mm): 0.1, enough that a run started at another frame
      agrees.

    The first frame is solved globally: the robot's root is placed at its mapped pose (so that
    a clip that starts facing any way, or far from the robot's home, starts right), then
    :func:`qpik.solve` of the mapped and posture tasks from the home pose, with ``restarts``
    random restarts. None by default: a restart's random configuration may win by a hair with
    a branch pinned at joint limits that the run then cannot leave (``punch``'s right shoulder
    at both its pitch and yaw limits, 62 mm mean keypoint error against 42 from home). Every
    task and limit is a built-in, so every frame runs in the compiled core
    (:func:`qpik.compiled.eligible`).

    A retargeter holds its tasks: run one motion at a time on it (one retargeter per thread).

    Args:
        model: The robot's MuJoCo model, with a free joint at its root.
        mapping: A :class:`qpik.retarget.Mapping` from the motion's bodies to the robot's.
        fps: Resample each motion to this rate [1/s] first; None keeps the motion's.
        max_velocity: The speed limits, as :class:`qpik.JointVelocityLimit` takes them (a pair
            for the root bounds it too); None for the model's own on its joints
            (``max_velocity:JOINT`` numerics, the free root's left out).
        floor, self_collision, contacts: Whether to add each (above).
        floor_margin: The floor's margin [m] (:class:`qpik.FloorLimit`).
        floor_speed: The fastest a robot point may come down towards the floor [m/s], > 0.
        smoothness: The low-acceleration cost [1/rad], >= 0.
        posture: The posture cost [1/rad], >= 0.
        shoulder_posture: The posture cost on a shoulder's hinges [1/rad], >= 0.
        restarts: Restarts of the first frame's solve, >= 0.
        step_time: The longest step [s]: a frame takes as many steps as its length needs.
        damping: The steps' damping :math:`\lambda`.
        collision_margin: The arms' margin to the body [m].
        stance_cost: The stance task's cost [1/m], > 0, or None for a strict priority.
        stance_speed: The fastest a stance target creeps towards its source foot [m/s], >= 0
            (0 holds it where the foot touched down).
        contact_height, contact_speed: The contact detector's thresholds [m], [m/s].
        seed: The first frame's restarts' seed.

    Raises:
        InvalidMapping: if the mapping names a body the robot lacks (the message lists those it
            has).
        InvalidParameter: for a bad option or a model without a free root joint.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        mapping: Mapping,
        *,
        fps: float | None = None,
        max_velocity: float | dict[str, Speed] | None = None,
        floor: bool = True,
        floor_margin: float = 0.003,
        floor_speed: float = FLOOR_SPEED,
        self_collision: bool = True,
        contacts: bool = True,
        smoothness: float = 1e-2,
        posture: float = 0.1,
        shoulder_posture: float = SHOULDER_POSTURE,
        restarts: int = 0,
        step_time: float = STEP_TIME,
        damping: float = 1e-3,
        collision_margin: float = 0.01,
        stance_cost: float | None = STANCE_COST,
        stance_speed: float = STANCE_SPEED,
        contact_height: float = CONTACT_HEIGHT,
        contact_speed: float = CONTACT_SPEED,
        seed: int = 0,
    ) -> None:
        mapping.check_model(model)
        if model.njnt == 0 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
            raise InvalidParameter("Retargeter needs a model whose first joint is a free root")
        self.model = model
        self.mapping = mapping
        self.fps = None if fps is None else positive(fps, "fps")
        self.restarts = count(restarts, "restarts")
        self.step_time = positive(step_time, "step_time")
        self.damping = positive(damping, "damping")
        self.contact_height = positive(contact_height, "contact_height")
        self.contact_speed = positive(contact_speed, "contact_speed")
        self.contacts = bool(contacts)
        self.stance_speed = positive(stance_speed, "stance_speed", allow_zero=True)
        self.seed = int(seed)
        self.entries = tuple(mapping.tables[-1])
        self.tasks = tuple(
            PoseTask(
                entry.robot_body,
                "body",
                position_cost=float(entry.position_weight),
                orientation_cost=float(entry.rotation_weight),
                priority=1,
            )
            for entry in self.entries
        )
        self.smoothness = (
            LowAccelerationTask(model, cost=float(smoothness), priority=1) if smoothness else None
        )
        posture = positive(posture, "posture", allow_zero=True)
        shoulder_posture = positive(shoulder_posture, "shoulder_posture", allow_zero=True)
        oriented = {e.robot_body for e in self.entries if e.rotation_weight > 0}
        self.shoulders = tuple(
            shoulder
            for shoulder in shoulders(model)
            if {shoulder.body, shoulder.parent} <= oriented and shoulder_posture
        )
        self.posture = None
        if posture or self.shoulders:
            self.posture = PostureTask(model, cost=posture, priority=1)
            costs = self.posture.cost.copy()
            for shoulder in self.shoulders:
                costs[shoulder.dofs] = shoulder_posture
            self.posture.cost = costs
            self.home = self.posture.target.copy()
        self.foot_entries = tuple(foot_entries(mapping))
        self.feet = tuple(robot for _, robot in self.foot_entries)
        hold, level = (1.0, 0) if stance_cost is None else (positive(stance_cost, "stance_cost"), 1)
        self.stance = {
            foot: PoseTask(
                foot, "body", position_cost=(hold, hold, 0.0), orientation_cost=0.0, priority=level
            )
            for foot in self.feet
        }
        self.speeds = (
            joint_speed_limit(model)
            if max_velocity is None
            else JointVelocityLimit(model, max_velocity)
        )
        limits: list[Limit] = [JointPositionLimit(model), self.speeds]
        if floor:
            reach = positive(floor_speed, "floor_speed") * self.step_time
            limits.append(
                FloorLimit(model, margin=floor_margin, detection_distance=floor_margin + reach)
            )
        if self_collision:
            limits.append(
                CollisionAvoidanceLimit(
                    model,
                    self_collision_rules(model),
                    minimum_distance=collision_margin,
                    detection_distance=collision_margin + 0.05,
                    max_step=0.02,
                )
            )
        self.limits = tuple(limits)
        self.frames_per_second = math.nan
        # One configuration per set of feet held, so that each keeps its compiled plan (a plan
        # is a configuration's, rebuilt when the list of tasks changes: 7 ms, some 10 frames);
        # a switch starts the smoothness term afresh. One limit list per step length.
        self._configurations: dict[tuple[str, ...], Configuration] = {}
        self._limits: dict[tuple[int, float], list[Limit]] = {}
        self.first_frame_time = math.nan

    def targets(self, motion: Motion) -> dict[PoseTask, np.ndarray]:
        """Each mapped task's targets ``(T, 4, 4)`` over a motion already scaled by the mapping
        (:meth:`Mapping.targets` of its last stage)."""
        positions, orientations = self.mapping.targets(motion, stage=len(self.mapping.tables) - 1)
        poses = np.zeros((*positions.shape[:2], 4, 4))
        poses[..., :3, :3] = quaternion.to_matrix(orientations)
        poses[..., :3, 3] = positions
        poses[..., 3, 3] = 1.0
        return {task: poses[:, k] for k, task in enumerate(self.tasks)}

    def posture_targets(self, targets: dict[PoseTask, np.ndarray]) -> np.ndarray:
        """The posture's targets ``(T, nq)``: the home keyframe, each shoulder's hinges at the
        angles that turn its body to its mapped orientation in its parent's mapped frame, on
        the branch nearer home (:func:`qpik.retarget.shoulders.near_angles`), in their
        ranges."""
        rotations = {task.frame: rows[:, :3, :3] for task, rows in targets.items()}
        frames = len(next(iter(rotations.values())))
        rows = np.broadcast_to(self.home, (frames, self.model.nq)).copy()
        for shoulder in self.shoulders:
            relative = rotations[shoulder.parent].transpose(0, 2, 1) @ rotations[shoulder.body]
            angles = near_angles(shoulder, relative)
            rows[:, shoulder.qpos] = np.clip(angles, shoulder.low, shoulder.high)
        return rows

    def in_contact(self, motion: Motion) -> dict[str, np.ndarray]:
        """Per robot foot, whether its human foot is in contact in each frame ``(T,)``, in a
        motion already scaled (:func:`qpik.retarget.contacts` at ``contact_height`` and
        ``contact_speed``)."""
        found = contacts(
            motion,
            [human for human, _ in self.foot_entries],
            height=self.contact_height,
            speed=self.contact_speed,
        )
        return {foot: found[:, k] for k, foot in enumerate(self.feet)}

    def run(self, motion: Motion) -> RobotMotion:
        """Retarget one motion: its :class:`qpik.retarget.RobotMotion`. Then
        :attr:`frames_per_second` is the frame loop's rate [frames/s] after the first frame, and
        :attr:`first_frame_time` the first frame's solve [s]; its ``metrics`` are
        :func:`qpik.retarget.metrics` of it against the motion, with the contacts held.

        Raises:
            InvalidParameter: if the motion lacks a body the mapping names.
            NoSolutionFound: if a frame's step has no solution (the message names the frame).
        """
        if self.fps is not None:
            motion = motion.resample(self.fps)
        scaled = self.mapping.scaled(motion)
        targets = self.targets(scaled)
        stance = self.in_contact(scaled) if self.contacts else {}
        followed: dict[Task, np.ndarray] = {task: rows for task, rows in targets.items()}
        if self.posture is not None:
            followed[self.posture] = self.posture_targets(targets)
            self.posture.set_target(followed[self.posture][0])
        start = time.perf_counter()
        config = Configuration(self.model)
        self._first_frame(config, targets)
        self.first_frame_time = time.perf_counter() - start
        start = time.perf_counter()
        qpos = np.empty((scaled.frames, self.model.nq))
        qpos[0] = config.q
        steps = math.ceil(1.0 / (scaled.fps * self.step_time) - 1e-9)
        dt = 1.0 / (scaled.fps * steps)
        if (steps, dt) not in self._limits:
            speeds = frame_speed_limit(self.model, self.speeds, steps, dt)
            self._limits[steps, dt] = [
                speeds if limit is self.speeds else limit for limit in self.limits
            ]
        limits = self._limits[steps, dt]
        anchors: dict[str, np.ndarray] = {}
        held = {}  # a contact's frames and the one after
        for foot, contact in stance.items():
            held[foot] = contact.copy()
            held[foot][1:] |= contact[:-1]
        mapped = {task.frame: rows for task, rows in targets.items()}
        for first, stop, feet in _segments(held, scaled.frames):
            anchors = {
                foot: anchors[foot] if foot in anchors else config.frame_pose(foot, "body")
                for foot in feet
            }
            frames = {task: rows[first:stop] for task, rows in followed.items()}
            for foot, anchor in anchors.items():
                rows = creep(anchor, mapped[foot][first:stop], self.stance_speed / scaled.fps)
                frames[self.stance[foot]] = rows
                anchors[foot] = rows[-1]
            moving = self._configurations.get(feet)
            if moving is None:
                moving = self._configurations[feet] = Configuration(self.model, config.q)
            elif moving is not config:
                moving.update(config.q)
            config = moving
            tasks: Sequence[Task] = [
                *(self.stance[foot] for foot in feet),
                *self.tasks,
                *([self.smoothness] if self.smoothness else []),
                *([self.posture] if self.posture else []),
            ]
            trajectory = track(
                config,
                tasks,
                frames,
                limits,
                dt=dt,
                steps_per_frame=steps,
                damping=self.damping,
            )
            qpos[first:stop] = trajectory.q
        elapsed = time.perf_counter() - start
        self.frames_per_second = (scaled.frames - 1) / elapsed if scaled.frames > 1 else math.inf
        robot = RobotMotion.from_qpos(self.model, qpos, scaled.fps)
        quality = metrics(
            robot,
            self.model,
            scaled,
            self.mapping,
            scaled=True,
            feet=self.foot_entries,
            contact=np.stack([stance[foot] for foot in self.feet], axis=1) if stance else None,
            frames_per_second=self.frames_per_second,
        )
        return dataclasses.replace(robot, metrics=quality)

    def _first_frame(self, config: Configuration, targets: dict[PoseTask, np.ndarray]) -> None:
        """The root at its mapped pose, then the frame solved with restarts."""
        root = self.mapping.robot_root
        for task, rows in targets.items():
            task.set_target(rows[0])
            if task.frame == root:
                q = config.q
                q[:3] = rows[0][:3, 3]
                q[3:7] = quaternion.from_matrix(rows[0][:3, :3])
                config.update(q)
        solve(
            config,
            [*self.tasks, *([self.posture] if self.posture else [])],
            [limit for limit in self.limits if not isinstance(limit, JointVelocityLimit)],
            tol=1e-3,
            max_iters=FIRST_FRAME_ITERS * (self.restarts + 1),
            restarts=self.restarts,
            seed=self.seed,
            damping=self.damping,
        )


def frame_speed_limit(
    model: mujoco.MjModel, speeds: JointVelocityLimit, steps: int, dt: float
) -> JointVelocityLimit:
    r"""The speed limit of each of a frame's ``steps`` steps of ``dt`` [s] such that the frame
    keeps ``speeds``: the same for hinges and slides and a free joint's position, whose steps
    add; a free or ball joint's angular speed :math:`\omega` shrunk to
    :math:`\omega / (1 + \tfrac34 (n - 1)\, \omega\, dt)`, as its steps' rotations compose:
    :math:`\log \prod_k e^{a_k} = \sum_k a_k + \tfrac12 \sum_{i<j} a_i \times a_j + \dots`,
    whose cross terms add at most :math:`\tfrac34 n (n - 1) c^2` per axis to the
    :math:`n c` of steps bounded by :math:`c` per axis."""
    if steps == 1:
        return speeds
    rotating = np.zeros(model.nv, dtype=bool)
    for joint in range(model.njnt):
        kind, first = model.jnt_type[joint], model.jnt_dofadr[joint]
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            rotating[first + 3 : first + 6] = True
        elif kind == mujoco.mjtJoint.mjJNT_BALL:
            rotating[first : first + 3] = True
    limit = speeds.max_velocity.copy()
    turns = rotating[speeds.dofs]
    limit[turns] /= 1.0 + 0.75 * (steps - 1) * limit[turns] * dt
    speed_of = dict(zip(speeds.dofs.tolist(), limit.tolist(), strict=True))
    table: dict[str, Speed] = {}
    for joint in speeds.joints:
        first, name = model.jnt_dofadr[joint], model.joint(joint).name
        kind = model.jnt_type[joint]
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            table[name] = (speed_of[first], speed_of[first + 3])
        else:
            table[name] = speed_of[first]
    return JointVelocityLimit(model, table)


def creep(anchor: np.ndarray, targets: np.ndarray, reach: float) -> np.ndarray:
    """A stance's targets ``(F, 4, 4)`` over ``F`` frames from ``anchor`` ``(4, 4)``: each
    frame's moves horizontally towards the foot's mapped target ``targets[f]`` by at most
    ``reach`` [m] (all the way where it is nearer); its height and orientation stay the
    anchor's."""
    rows = np.broadcast_to(anchor, (len(targets), 4, 4)).copy()
    point = anchor[:2, 3].copy()
    for frame, target in enumerate(targets):
        gap = target[:2, 3] - point
        distance = float(np.hypot(*gap))
        point += gap if distance <= reach else gap * (reach / distance)
        rows[frame, :2, 3] = point
    return rows


def _segments(stance: dict[str, np.ndarray], frames: int) -> list[tuple[int, int, tuple[str, ...]]]:
    """Frames 1 to T-1 as runs ``(first, stop, feet in contact)`` of one contact state."""
    runs: list[tuple[int, int, tuple[str, ...]]] = []
    for frame in range(1, frames):
        feet = tuple(foot for foot, contact in stance.items() if contact[frame])
        if runs and runs[-1][2] == feet:
            runs[-1] = (runs[-1][0], frame + 1, feet)
        else:
            runs.append((frame, frame + 1, feet))
    return runs
