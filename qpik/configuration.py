"""Configuration: a MuJoCo model with its state, kinematics, frame poses and Jacobians."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Literal, NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from ._validate import finite_array
from .exceptions import InvalidFrame, InvalidParameter, OutsideJointRange

FrameKind = Literal["body", "site", "geom"]

_OBJECT_TYPES: dict[str, mujoco.mjtObj] = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
}

RANGE_TOLERANCE = 1e-9
"""How far [rad or m] a joint may sit past its range before :class:`OutsideJointRange` warns:
rounding, as of a configuration that a solve left at a bound, does not count."""

_JACOBIANS = {"body": mujoco.mj_jacBody, "site": mujoco.mj_jacSite, "geom": mujoco.mj_jacGeom}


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
    if kind not in _OBJECT_TYPES:
        raise InvalidParameter(f"frame kind must be one of {sorted(_OBJECT_TYPES)}, got {kind!r}")
    index = mujoco.mj_name2id(model, _OBJECT_TYPES[kind], name) if isinstance(name, str) else -1
    if index < 0:
        count = {"body": model.nbody, "site": model.nsite, "geom": model.ngeom}[kind]
        names = (mujoco.mj_id2name(model, _OBJECT_TYPES[kind], i) for i in range(count))
        raise InvalidFrame(str(name), kind, (n for n in names if n))
    return int(index)


def joints_outside_ranges(model: mujoco.MjModel, q: np.ndarray) -> list[str]:
    """The limited hinge and slide joints of ``model`` that ``q`` ``(nq,)`` puts outside their
    range by more than :data:`RANGE_TOLERANCE`, each as "name = value (range [low, high])"."""
    scalar = np.isin(model.jnt_type, (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE))
    joints = np.flatnonzero(scalar & (model.jnt_limited != 0))
    values = q[model.jnt_qposadr[joints]]
    low, high = model.jnt_range[joints].T
    outside = (values < low - RANGE_TOLERANCE) | (values > high + RANGE_TOLERANCE)
    return [
        f"{model.joint(j).name or f'joint {j}'} = {v:.4g} (range [{a:.4g}, {b:.4g}])"
        for j, v, a, b in zip(
            joints[outside], values[outside], low[outside], high[outside], strict=True
        )
    ]


class Configuration:
    """A robot configuration ``q`` with its forward kinematics.

    Args:
        model: The MuJoCo model.
        q: Initial configuration ``(nq,)``; by default the keyframe "home" if the model has one,
            else ``model.qpos0``.
    """

    def __init__(self, model: mujoco.MjModel, q: npt.ArrayLike | None = None) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self._frames: dict[tuple[str, str], Frame] = {}
        home = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
        self.update(model.key_qpos[home] if q is None and home >= 0 else q)
        self._range_warned: np.ndarray | None = None
        self.warn_outside_ranges(stacklevel=2)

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
        outside = joints_outside_ranges(self.model, self.data.qpos)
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

    def update(self, q: npt.ArrayLike | None = None) -> None:
        """Set the configuration to ``q`` ``(nq,)`` (``model.qpos0`` if None) and run kinematics."""
        if q is None:
            q = self.model.qpos0
        self.data.qpos[:] = finite_array(q, "q", (self.model.nq,))
        self._kinematics()

    def _kinematics(self) -> None:
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def integrate(self, dq: npt.ArrayLike) -> None:
        r"""Move by the tangent displacement ``dq`` ``(nv,)``: :math:`q \gets q \oplus \Delta q`."""
        displacement = finite_array(dq, "dq", (self.model.nv,))
        mujoco.mj_integratePos(self.model, self.data.qpos, displacement, 1.0)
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
    configurations qpik builds itself along a run (whose start warned already)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutsideJointRange)
        return Configuration(model, q)
