"""A robot's motion: its configurations over time, saved as ``.npz`` or in GMR's pickle layout."""

from __future__ import annotations

import math
import os
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import numpy.typing as npt

from .._util.output import check_output
from ..exceptions import InvalidJoint, InvalidMotion, InvalidParameter

if TYPE_CHECKING:
    from .quality import Metrics

GMR_KEYS = ("fps", "root_pos", "root_rot", "dof_pos", "local_body_pos", "link_body_list")
"""The keys of the dictionary GMR pickles for a retargeted motion (its root_rot x, y, z, w)."""


@dataclass(frozen=True)
class RobotMotion:
    """A floating-base robot's configurations, frame by frame.

    Attributes:
        fps: Frames per second [1/s].
        qpos: ``(T, nq)`` configurations: the free root joint's position and quaternion
            ``[w, x, y, z]`` first, then the other joints (MuJoCo's order).
        joint_names: The names of the ``n`` joints after the root, in ``dof_pos``'s columns.
        metrics: The retargeting's :class:`~qpik.retarget.quality.Metrics`, where computed.

    ``qpos`` is a read-only copy; ``root_pos``, ``root_rot`` and ``dof_pos`` are views of it.
    """

    fps: float
    qpos: np.ndarray
    joint_names: tuple[str, ...]
    metrics: Metrics | None = None

    def __post_init__(self) -> None:
        qpos = np.array(self.qpos, dtype=float)
        names = tuple(self.joint_names)
        if qpos.ndim != 2 or qpos.shape[0] < 1 or qpos.shape[1] != 7 + len(names):
            raise InvalidParameter(
                f"qpos must have shape (T, {7 + len(names)}) (root position 3, root quaternion "
                f"4, then {len(names)} joints), got {qpos.shape}"
            )
        if not np.isfinite(qpos).all():
            frame = int(np.argwhere(~np.isfinite(qpos))[0][0])
            raise InvalidParameter(f"qpos holds a non-finite value at frame {frame}")
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise InvalidParameter(f"fps must be a positive number, got {self.fps!r}")
        qpos.flags.writeable = False
        object.__setattr__(self, "qpos", qpos)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "fps", float(self.fps))

    @classmethod
    def from_qpos(
        cls,
        model: mujoco.MjModel,
        qpos: npt.ArrayLike,
        fps: float,
        metrics: Metrics | None = None,
    ) -> RobotMotion:
        """The motion of ``model`` (a free joint first, then hinges and slides) through ``qpos``
        ``(T, nq)`` at ``fps``."""
        joint_names = robot_joint_names(model)
        values = np.asarray(qpos, dtype=float)
        if values.ndim != 2 or values.shape[1] != model.nq:
            raise InvalidParameter(f"qpos must have shape (T, {model.nq}), got {values.shape}")
        return cls(fps, values, joint_names, metrics)

    @property
    def frames(self) -> int:
        """The number of frames ``T``."""
        return int(self.qpos.shape[0])

    def __len__(self) -> int:
        return self.frames

    @property
    def root_pos(self) -> np.ndarray:
        """``(T, 3)`` root positions [m]."""
        return self.qpos[:, :3]

    @property
    def root_rot(self) -> np.ndarray:
        """``(T, 4)`` root quaternions ``[w, x, y, z]`` (GMR's pickle holds ``[x, y, z, w]``)."""
        return self.qpos[:, 3:7]

    @property
    def dof_pos(self) -> np.ndarray:
        """``(T, n)`` joint positions [rad or m] after the root, in ``joint_names``' order."""
        return self.qpos[:, 7:]

    def save(self, path: str | os.PathLike[str], *, model: mujoco.MjModel | None = None) -> Path:
        """Write the motion; returns the path.

        ``.npz``: ``fps``, ``qpos``, ``root_pos``, ``root_rot`` (w, x, y, z), ``dof_pos``,
        ``joint_names``. ``.pkl``: GMR's dictionary (:data:`GMR_KEYS`) with ``root_rot`` as
        ``[x, y, z, w]`` as GMR writes it, plus ``joint_names``; given ``model``,
        ``local_body_pos (T, nbody − 1, 3)`` holds the body positions with the root at the origin
        unturned and ``link_body_list`` their names, as GMR's dataset script writes them (else
        both None, as its single-clip scripts write them).
        """
        target = check_output(path, (".npz", ".pkl"), "robot motion")
        if target.suffix.lower() == ".npz":
            np.savez(
                target,
                fps=np.array(self.fps),
                qpos=self.qpos,
                root_pos=self.root_pos,
                root_rot=self.root_rot,
                dof_pos=self.dof_pos,
                joint_names=np.array(self.joint_names),
            )
            return target
        bodies: list[str] | None = None
        local: np.ndarray | None = None
        if model is not None:
            if robot_joint_names(model) != self.joint_names:
                raise InvalidJoint("the model's joints are not the motion's joint_names")
            bodies, local = _local_body_positions(model, self.dof_pos)
        data = {
            "fps": self.fps,
            "root_pos": np.array(self.root_pos),
            "root_rot": np.array(self.root_rot[:, [1, 2, 3, 0]]),
            "dof_pos": np.array(self.dof_pos),
            "local_body_pos": local,
            "link_body_list": bodies,
            "joint_names": list(self.joint_names),
        }
        with open(target, "wb") as stream:
            pickle.dump(data, stream)
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RobotMotion:
        """Read a motion that :meth:`save` wrote, or a GMR pickle (whose joints, without
        ``joint_names``, are named ``dof_0``, ``dof_1``, ...). Only open pickles you trust: a
        pickle can run code as it loads."""
        file = Path(path)
        where = str(file)
        if not file.is_file():
            raise InvalidMotion(f"{where}: no such robot motion file")
        try:
            if file.suffix == ".npz":
                with np.load(file, allow_pickle=False) as archive:
                    data: dict[str, Any] = {key: archive[key] for key in archive.files}
                names = tuple(str(name) for name in data.get("joint_names", ()))
                return cls(float(data["fps"]), data["qpos"], names)
            with open(file, "rb") as stream:
                data = pickle.load(stream)
            rot = np.asarray(data["root_rot"], dtype=float)[:, [3, 0, 1, 2]]
            dof = np.asarray(data["dof_pos"], dtype=float)
            qpos = np.concatenate([np.asarray(data["root_pos"], dtype=float), rot, dof], axis=1)
            named = data.get("joint_names") or [f"dof_{i}" for i in range(dof.shape[1])]
            return cls(float(data["fps"]), qpos, tuple(named))
        except (KeyError, IndexError, ValueError, TypeError, OSError, pickle.UnpicklingError) as e:
            raise InvalidMotion(f"{where}: not a robot motion ({type(e).__name__}: {e})") from None


def robot_joint_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """The names of the joints after ``model``'s free root joint, which must come first."""
    if model.njnt < 1 or int(model.jnt_type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
        raise InvalidJoint("a robot motion needs a floating base: the model's first joint free")
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    ball = int(mujoco.mjtJoint.mjJNT_BALL)
    others = [j for j in range(1, model.njnt) if int(model.jnt_type[j]) in (free, ball)]
    if others:
        raise InvalidJoint(
            f"a robot motion's joints after the root are hinges and slides; "
            f"{model.joint(others[0]).name!r} is not"
        )
    return tuple(model.joint(j).name for j in range(1, model.njnt))


def _local_body_positions(
    model: mujoco.MjModel, dof_pos: np.ndarray
) -> tuple[list[str], np.ndarray]:
    """Body names (the world left out) and their positions ``(T, nbody − 1, 3)`` with the root
    at the origin, unturned."""
    data = mujoco.MjData(model)
    positions = np.empty((len(dof_pos), model.nbody - 1, 3))
    for frame, joints in enumerate(dof_pos):
        data.qpos[:7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
        data.qpos[7:] = joints
        mujoco.mj_kinematics(model, data)
        positions[frame] = data.xpos[1:]
    return [model.body(i).name for i in range(1, model.nbody)], positions
