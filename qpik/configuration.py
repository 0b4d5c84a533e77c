"""Configuration: a MuJoCo model with its state, kinematics, frame poses and Jacobians."""

from __future__ import annotations

import contextlib
import copy
import warnings
import weakref
from collections.abc import Callable
from typing import Any, Literal, NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from ._native import core
from ._util.readonly import read_only
from ._util.validate import finite_array
from .exceptions import (
    InvalidConfiguration,
    InvalidFrame,
    InvalidParameter,
    OutsideJointRange,
    UnknownKeyframe,
)

FrameKind = Literal["body", "site", "geom"]

OBJECT_TYPES: dict[str, mujoco.mjtObj] = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
}
"""MuJoCo's object type of each frame kind."""

RANGE_TOLERANCE = 1e-9
"""How far [rad or m] a joint may sit past its range before :class:`OutsideJointRange` warns:
rounding, as of a configuration that a solve left at a bound, does not count."""

_JACOBIANS = {"body": mujoco.mj_jacBody, "site": mujoco.mj_jacSite, "geom": mujoco.mj_jacGeom}

SMALLEST_QUATERNION_NORM = 1e-9
"""A ball or free joint's quaternion shorter than this has no direction: ``q`` is refused."""


class Frame(NamedTuple):
    """A frame of a configuration: its index and live views of its world pose.

    Attributes:
        id: Index of the body, site or geom in the model.
        position: View ``(3,)`` of its world position, kept current by the configuration.
        rotation: View ``(9,)`` of its world rotation matrix, row-major.
        jacobian: MuJoCo's ``mj_jacBody``, ``mj_jacSite`` or ``mj_jacGeom``.
    """

    id: int
    position: np.ndarray
    rotation: np.ndarray
    jacobian: Callable[..., None]


def frame_id(model: mujoco.MjModel, name: str, kind: str) -> int:
    """Index of the frame ``name`` of ``kind`` in ``model``.

    Raises:
        InvalidParameter: if ``kind`` is not "body", "site" or "geom".
        InvalidFrame: if the model has no such frame; the message lists those it has.
    """
    if kind not in OBJECT_TYPES:
        raise InvalidParameter(f"frame kind must be one of {sorted(OBJECT_TYPES)}, got {kind!r}")
    index = mujoco.mj_name2id(model, OBJECT_TYPES[kind], name) if isinstance(name, str) else -1
    if index < 0:
        count = {"body": model.nbody, "site": model.nsite, "geom": model.ngeom}[kind]
        names = (mujoco.mj_id2name(model, OBJECT_TYPES[kind], i) for i in range(count))
        raise InvalidFrame(str(name), kind, (n for n in names if n))
    return int(index)


class LimitedJoints(NamedTuple):
    """A model's limited hinge and slide joints: indices, ``qpos`` addresses, range ends."""

    joints: np.ndarray
    qpos: np.ndarray
    low: np.ndarray
    high: np.ndarray


def limited_joints(model: mujoco.MjModel) -> LimitedJoints:
    """The limited hinge and slide joints of ``model``, in model order, with their ranges as
    ``model.jnt_limited`` and ``model.jnt_range`` hold them now (read-only arrays).

    The answer is cached per model and keyed on those two arrays' values, so an edit of the
    ranges in place is seen by the next call (the key costs well under a microsecond).
    """
    key = model.jnt_limited.tobytes() + model.jnt_range.tobytes()
    try:
        cached = _LIMITED.get(model)
    except TypeError:  # a model that cannot be weakly referenced: nothing cached
        cached = None
    if cached is not None and cached[0] == key:
        return cached[1]
    scalar = np.isin(model.jnt_type, (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE))
    joints = np.flatnonzero(scalar & (model.jnt_limited != 0))
    low, high = model.jnt_range[joints].T
    qpos = model.jnt_qposadr[joints].astype(np.intc)
    found = LimitedJoints(*map(read_only, (joints, qpos, low, high)))
    try:
        _LIMITED[model] = (key, found)
    except TypeError:
        pass
    return found


_LIMITED: weakref.WeakKeyDictionary[mujoco.MjModel, tuple[bytes, LimitedJoints]]
_LIMITED = weakref.WeakKeyDictionary()


def joints_outside_ranges(
    model: mujoco.MjModel, limited: LimitedJoints, q: np.ndarray
) -> list[str]:
    """The ``limited`` joints of ``model`` that ``q`` ``(nq,)`` puts outside their range by more
    than :data:`RANGE_TOLERANCE`, each as "name = value (range [low, high])"."""
    values = q[limited.qpos]
    outside = (values < limited.low - RANGE_TOLERANCE) | (values > limited.high + RANGE_TOLERANCE)
    if not outside.any():
        return []
    low, high = limited.low[outside], limited.high[outside]
    return [
        f"{model.joint(j).name or f'joint {j}'} = {v:.4g} (range [{a:.4g}, {b:.4g}])"
        for j, v, a, b in zip(limited.joints[outside], values[outside], low, high, strict=True)
    ]


def keyframe_names(model: mujoco.MjModel) -> list[str]:
    """Names of the model's keyframes, in model order (unnamed ones as ``"#index"``)."""
    return [model.key(i).name or f"#{i}" for i in range(model.nkey)]


def start_configuration(model: mujoco.MjModel, keyframe: str | None = None) -> np.ndarray:
    """Where a configuration starts, ``(nq,)``, a copy.

    The keyframe named ``keyframe`` if given; else the keyframe "home" if the model has one,
    else its first keyframe if it has any, else ``model.qpos0``.

    Raises:
        UnknownKeyframe: if the model has no keyframe ``keyframe``; the message lists those it has.
    """
    if keyframe is not None:
        index = (
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe)
            if isinstance(keyframe, str)
            else -1
        )
        if index < 0:
            names = ", ".join(repr(n) for n in keyframe_names(model)) or "none"
            raise UnknownKeyframe(
                f"the model has no keyframe named {keyframe!r}; its keyframes are: {names}"
            )
        return np.array(model.key_qpos[index])
    home = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if home >= 0:
        return np.array(model.key_qpos[home])
    return np.array(model.key_qpos[0] if model.nkey else model.qpos0)


def quaternion_addresses(model: mujoco.MjModel) -> np.ndarray:
    """``(n, 4)`` indices into ``q`` of each ball and free joint's quaternion ``[w, x, y, z]``."""
    starts = []
    for joint in range(model.njnt):
        kind = int(model.jnt_type[joint])
        if kind == mujoco.mjtJoint.mjJNT_BALL:
            starts.append(int(model.jnt_qposadr[joint]))
        elif kind == mujoco.mjtJoint.mjJNT_FREE:
            starts.append(int(model.jnt_qposadr[joint]) + 3)
    return np.array(starts, dtype=int).reshape(-1, 1) + np.arange(4)


class Configuration:
    """A robot configuration ``q`` with its forward kinematics.

    The configuration owns a ``mujoco.MjData`` (:attr:`data`). Set ``q`` through :meth:`update`
    or :meth:`integrate`, which run the kinematics that poses, Jacobians and tasks read. Writing
    ``config.data.qpos`` directly leaves them stale, and nothing detects it (checking would cost
    every step): call :meth:`sync` after such a write. :attr:`model` and :attr:`data` are
    read-only (the compiled core holds their pointers): make a new configuration for another
    model, or a copy for another state.

    Each ball and free joint's quaternion in ``q`` is normalised by :meth:`update` (as
    ``mj_integratePos`` and ``mj_kinematics`` treat it), so :attr:`q` always holds unit
    quaternions; a zero quaternion has no rotation and is refused.

    The configuration remembers the displacement it last integrated (:attr:`previous_dq`),
    which :class:`qpik.LowAccelerationTask` and :class:`qpik.AccelerationLimit` compare the
    next step with; a fresh configuration has none, and :meth:`update` (a jump) forgets it.

    Copies are exact and independent: ``copy.copy`` shares the model and copies the state (the
    previous displacement included), ``copy.deepcopy`` and ``pickle`` copy both; each copy looks
    its frames up afresh.

    Args:
        model: The MuJoCo model.
        q: Initial configuration ``(nq,)``. By default the keyframe ``keyframe`` if given, else
            the keyframe "home" if the model has one, else its first keyframe if it has any, else
            ``model.qpos0`` (:func:`start_configuration`).
        keyframe: Name of the keyframe to start from; not together with ``q``.

    Raises:
        UnknownKeyframe: if the model has no keyframe ``keyframe``; the message lists those it has.
        InvalidParameter: if both ``q`` and ``keyframe`` are given.
        InvalidConfiguration: if a ball or free joint's quaternion in ``q`` is zero.
    """

    def __init__(
        self, model: mujoco.MjModel, q: npt.ArrayLike | None = None, keyframe: str | None = None
    ) -> None:
        self._start(model, q, keyframe)
        self.warn_outside_ranges(stacklevel=2)

    def _start(self, model: mujoco.MjModel, q: npt.ArrayLike | None, keyframe: str | None) -> None:
        """Everything the constructor does but the range warning."""
        if q is not None and keyframe is not None:
            raise InvalidParameter("give a start q or a keyframe name, not both")
        self._model = model
        self._data = mujoco.MjData(model)
        self._frames: dict[tuple[str, str], Frame] = {}
        self._quaternions = quaternion_addresses(model)
        # The last integrated dq, NaN for none; the compiled core reads and writes it in place.
        self._previous = np.full(model.nv, np.nan)
        self.update(start_configuration(model, keyframe) if q is None else q)
        self._range_warned: np.ndarray | None = None

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model, read-only."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The configuration's ``mujoco.MjData``. The attribute cannot be replaced (the compiled
        core holds its pointer); its arrays are MuJoCo's (after writing ``qpos``, :meth:`sync`)."""
        return self._data

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_frames"]  # its views belong to this MjData, not to a copy's
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._frames = {}

    def __copy__(self) -> Configuration:
        copied = Configuration.__new__(Configuration)
        state = self.__getstate__()
        copied.__setstate__(
            {**state, "_data": copy.copy(self.data), "_previous": self._previous.copy()}
        )
        return copied

    def warn_outside_ranges(self, stacklevel: int = 2) -> None:
        """Warn with :class:`OutsideJointRange`, naming the joints, if ``q`` is outside some
        joint ranges; at most once for the same ``q``. The constructor and :func:`qpik.solve`
        call it (not :meth:`update`, which loops call every step).

        Args:
            stacklevel: As for :func:`warnings.warn`, counted from the caller of this method:
                2 points the warning at its caller's caller.
        """
        if self._range_warned is not None and np.array_equal(self._range_warned, self.data.qpos):
            return
        outside = joints_outside_ranges(self.model, limited_joints(self.model), self.data.qpos)
        if outside:
            self._range_warned = self.q
            warnings.warn(
                f"q is outside the range of {len(outside)} joint"
                f"{'s' if len(outside) > 1 else ''}: {'; '.join(outside)}; a JointPositionLimit "
                "lets them move back toward their ranges, never further out",
                OutsideJointRange,
                stacklevel=stacklevel + 1,
            )

    @property
    def q(self) -> np.ndarray:
        """A copy of the configuration ``(nq,)``."""
        return self.data.qpos.copy()

    @property
    def previous_dq(self) -> np.ndarray | None:
        """A copy of the displacement ``(nv,)`` that :meth:`integrate` last applied, or None if
        there is none: a fresh configuration, or one set by :meth:`update` since."""
        return None if self.model.nv == 0 or np.isnan(self._previous[0]) else self._previous.copy()

    def update(self, q: npt.ArrayLike | None = None) -> None:
        """Set the configuration to ``q`` ``(nq,)`` (``model.qpos0`` if None) and run kinematics.

        Ball and free joints' quaternions are normalised. It is a jump, not a step: the
        configuration forgets its previous displacement (:attr:`previous_dq` becomes None).

        Raises:
            InvalidShape: if ``q`` is not ``(nq,)``.
            NonFiniteValue: if ``q`` holds NaN or infinity.
            InvalidConfiguration: if a ball or free joint's quaternion is zero.
            ConcurrentUse: while another thread's step, solve, track, integration or update of
                this configuration runs.
        """
        if q is None:
            q = self.model.qpos0
        values = finite_array(q, "q", (self.model.nq,))
        if len(self._quaternions):
            quaternions = values[self._quaternions]
            norms = np.sqrt(np.einsum("ij,ij->i", quaternions, quaternions))
            if norms.min() < SMALLEST_QUATERNION_NORM:
                joint = self.model.joint(self._joint_of_qpos(int(np.argmin(norms)))).name
                raise InvalidConfiguration(
                    f"joint {joint!r} has quaternion {quaternions[np.argmin(norms)]} in q: a "
                    f"rotation needs a non-zero quaternion [w, x, y, z] (norm >= "
                    f"{SMALLEST_QUATERNION_NORM:g}), e.g. [1, 0, 0, 0]"
                )
            values[self._quaternions] = quaternions / norms[:, None]
        with self._claimed():
            self.data.qpos[:] = values
            self._previous.fill(np.nan)
            self._kinematics()

    def sync(self) -> None:
        """Run the kinematics again after ``data.qpos`` was written directly; the same checks and
        normalisation as :meth:`update`."""
        self.update(self.data.qpos)

    def _joint_of_qpos(self, quaternion: int) -> int:
        address = int(self._quaternions[quaternion, 0])
        return int(np.flatnonzero(self.model.jnt_qposadr <= address)[-1])

    def _kinematics(self) -> None:
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def _claimed(self) -> contextlib.AbstractContextManager[object]:
        """A context in which this thread reads or moves :attr:`data` in Python: entering it, or
        a compiled call on this configuration from another thread while it lasts, raises
        :class:`qpik.exceptions.ConcurrentUse` (the compiled core's calls claim it likewise)."""
        return contextlib.nullcontext() if core is None else core.Claim(self.data._address)

    def integrate(self, dq: npt.ArrayLike) -> None:
        r"""Move by the tangent displacement ``dq`` ``(nv,)``: :math:`q \gets q \oplus \Delta q`,
        and remember ``dq`` as :attr:`previous_dq`; :class:`qpik.ConcurrentUse` while another
        thread's step, solve, track, integration or update of this configuration runs."""
        if (  # the compiled core checks, integrates and records a float array in one call
            core is not None
            and type(dq) is np.ndarray
            and dq.dtype == np.float64
            and dq.ndim == 1
            and dq.flags.c_contiguous
            and core.integrate(self.model._address, self.data._address, dq, self._previous)
        ):
            return
        displacement = finite_array(dq, "dq", (self.model.nv,))
        with self._claimed():
            mujoco.mj_integratePos(self.model, self.data.qpos, displacement, 1.0)
            self._previous[:] = displacement
            self._kinematics()

    def frame(self, name: str, kind: FrameKind) -> Frame:
        """A frame's index and live views of its pose, looked up once and cached.

        Raises:
            InvalidParameter: if ``kind`` is not "body", "site" or "geom".
            InvalidFrame: if the model has no such frame; the message lists those it has.
        """
        key = (name, kind)
        if not isinstance(name, str) or not isinstance(kind, str) or key not in self._frames:
            index = frame_id(self.model, name, kind)
            position, rotation = {
                "body": (self.data.xpos, self.data.xmat),
                "site": (self.data.site_xpos, self.data.site_xmat),
                "geom": (self.data.geom_xpos, self.data.geom_xmat),
            }[kind]
            self._frames[key] = Frame(index, position[index], rotation[index], _JACOBIANS[kind])
        return self._frames[key]

    def frame_pose(self, name: str, kind: FrameKind = "site") -> np.ndarray:
        """Pose of a frame in the world: the 4x4 transform ``transform_frame_to_world``."""
        frame = self.frame(name, kind)
        pose = np.eye(4)
        pose[:3, :3] = frame.rotation.reshape(3, 3)
        pose[:3, 3] = frame.position
        return pose

    def frame_jacobian(self, name: str, kind: FrameKind = "site") -> np.ndarray:
        """World-frame Jacobian ``(6, nv)`` of a frame: linear velocity rows, then angular rows."""
        jacobian = np.empty((6, self.model.nv))
        self.frame_jacobian_into(self.frame(name, kind), jacobian)
        return jacobian

    def frame_jacobian_into(self, frame: Frame, jacobian: np.ndarray) -> None:
        """Write a frame's world Jacobian into ``jacobian`` ``(6, nv)``, linear rows first."""
        frame.jacobian(self.model, self.data, jacobian[:3], jacobian[3:], frame.id)


def quiet_configuration(model: mujoco.MjModel, q: npt.ArrayLike | None = None) -> Configuration:
    """``Configuration(model, q)`` without the :class:`OutsideJointRange` warning, for the
    configurations qpik builds itself along a run (whose start warned already). Safe in threads,
    unlike a ``warnings.catch_warnings`` block, which changes the filters of every thread."""
    config = Configuration.__new__(Configuration)
    config._start(model, q, None)
    config._range_warned = config.q  # as if warned: solve() does not warn of it again
    return config
