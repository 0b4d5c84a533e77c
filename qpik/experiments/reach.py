"""Reachability maps: per voxel of an arm's workspace, the share of a fixed set of orientations
its frame reaches there (the reachability index of Zacharias, Borst and Hirzinger, 2007)."""

from __future__ import annotations

import itertools
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import mujoco
import numpy as np

from .._util.readonly import read_only
from .._util.validate import count, positive, random_seed
from ..configuration import OBJECT_TYPES, Configuration, frame_id
from ..exceptions import InvalidFrame, InvalidParameter
from ..limits.joint_position import JointPositionLimit
from ..robots import load_robot
from ..tasks.pose import PoseTask
from ..tasks.task import Task

MAX_VOXELS = 100_000
"""Most voxels within reach a map solves; a finer grid is refused with a coarser one to use."""

FK_SAMPLES = 4096
"""Random configurations whose frame positions bound the workspace box."""

BOX_MARGIN = 0.05
"""The sampled box is widened by this share of its extent on each side (samples rarely reach
the extremes); an axis along which the frame never moves (a planar arm's) stays one layer."""

SOLVE_OPTIONS: dict[str, Any] = {"tol": 1e-3, "max_iters": 300, "restarts": 3}
"""How each pose is solved unless the call says otherwise: 1 mm and 1e-3 rad, at most 300 steps
over the first attempt and 3 restarts from random configurations."""

CHUNK = 2048
"""Solves per call of the batch on the local path, between two updates of the progress."""

PSI = 1.533751168755204288118041
"""The real root of ψ⁴ = ψ + 4, the second step of the super-Fibonacci spiral."""

Progress = Callable[[int, int], None]
"""``progress(done, total)``: called as the map goes, with the solves done and to do."""


def orientation_set(count: int) -> np.ndarray:
    """``(count, 4)`` unit quaternions ``[w, x, y, z]`` spread evenly over SO(3).

    The super-Fibonacci spiral (Alexa, CVPR 2022): for ``s = i + ½``,

    .. math::

        q_i = \\left(\\sqrt{s/n} \\sin\\tfrac{2\\pi s}{\\sqrt 2},\\ \\sqrt{s/n}
        \\cos\\tfrac{2\\pi s}{\\sqrt 2},\\ \\sqrt{1 - s/n} \\sin\\tfrac{2\\pi s}{\\psi},\\
        \\sqrt{1 - s/n} \\cos\\tfrac{2\\pi s}{\\psi}\\right)

    with ψ⁴ = ψ + 4 (each flipped to ``w >= 0``, the same rotation): deterministic, the same
    for every voxel, and of low discrepancy.
    """
    s = np.arange(count) + 0.5
    radius = np.sqrt(s / count)
    other = np.sqrt(1.0 - s / count)
    alpha = 2.0 * np.pi * s / math.sqrt(2.0)
    beta = 2.0 * np.pi * s / PSI
    quaternions = np.stack(
        [
            radius * np.sin(alpha),
            radius * np.cos(alpha),
            other * np.sin(beta),
            other * np.cos(beta),
        ],
        axis=-1,
    )
    return quaternions * np.where(quaternions[:, :1] < 0.0, -1.0, 1.0)  # w >= 0


@dataclass(frozen=True)
class ReachMap:
    """A reachability map: which orientations a frame reaches at each voxel centre.

    Attributes:
        robot: The robot's name or path, as given.
        frame: The frame mapped, and its ``kind`` ("site", "body" or "geom").
        grid: Voxel edge [m].
        x, y, z: Voxel centres along each world axis [m], ``(nx,)``, ``(ny,)``, ``(nz,)``.
        orientations: ``(K, 4)`` the orientations tried at every voxel, ``[w, x, y, z]``;
            ``(0, 4)`` for a map of positions alone.
        reached: ``(nx, ny, nz, max(K, 1))`` whether each orientation (or the position alone)
            was reached at each voxel centre.
        within: ``(nx, ny, nz)`` voxels whose centre lies within :attr:`reach` of :attr:`base`,
            the ones solved; the others cannot be reached and are False in ``reached``.
        base: The first joint's anchor on the chain to the frame, ``(3,)`` [m].
        reach: The chain's length from :attr:`base` to the frame [m], a bound on its distance.
        seconds: Wall time of the solves [s].
    """

    robot: str
    frame: str
    kind: str
    grid: float
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    orientations: np.ndarray
    reached: np.ndarray
    within: np.ndarray
    base: np.ndarray
    reach: float
    seconds: float

    @property
    def index(self) -> np.ndarray:
        """``(nx, ny, nz)`` the reachability index: the share of orientations reached."""
        return self.reached.mean(axis=-1)

    @property
    def solves(self) -> int:
        """Poses solved: voxels within reach times orientations."""
        return int(self.within.sum()) * self.reached.shape[-1]

    def voxel(self, point: np.ndarray) -> tuple[int, int, int]:
        """Indices of the voxel that holds ``point`` ``(3,)`` [m].

        Raises:
            InvalidParameter: if the point lies outside the map's grid.
        """
        indices = []
        for axis, value in zip((self.x, self.y, self.z), np.asarray(point, float), strict=True):
            i = round((value - axis[0]) / self.grid)
            if not 0 <= i < len(axis) or abs(value - axis[i]) > 0.5 * self.grid + 1e-9:
                raise InvalidParameter(f"the point {point} lies outside the map's grid")
            indices.append(int(i))
        return indices[0], indices[1], indices[2]

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the map as a compressed ``.npz`` (:meth:`load` reads it back)."""
        np.savez_compressed(path, **{name: getattr(self, name) for name in FIELDS})

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ReachMap:
        """Read a map that :meth:`save` wrote."""
        with np.load(path, allow_pickle=False) as stored:
            values = {name: stored[name] for name in FIELDS}
        arrays = {name: read_only(values[name]) for name in ARRAYS}
        return cls(
            robot=str(values["robot"]),
            frame=str(values["frame"]),
            kind=str(values["kind"]),
            grid=float(values["grid"]),
            reach=float(values["reach"]),
            seconds=float(values["seconds"]),
            **arrays,
        )

    def plot(self, path: str | os.PathLike[str]) -> None:
        """Write a PNG of slices of the index: vertical through the base (x–z, y–z) and
        horizontal at four heights (x–y); one x–y slice for a planar map. Voxels out of reach
        are left blank.

        Raises:
            MissingDependency: if matplotlib is not installed (``pip install "qpik[plot]"``).
        """
        from .plot import check_plotting

        check_plotting()
        import matplotlib.pyplot as plt

        i = int(np.abs(self.x - self.base[0]).argmin())  # the slices nearest the base
        j = int(np.abs(self.y - self.base[1]).argmin())
        index = np.where(self.within, self.index, np.nan)
        heights = np.unique(np.linspace(0, len(self.z) - 1, 6).round().astype(int)[1:-1])
        slices = [
            ("x", "z", self.x, self.z, index[:, j, :], f"y = {self.y[j]:.2f} m"),
            ("y", "z", self.y, self.z, index[i, :, :], f"x = {self.x[i]:.2f} m"),
            *[
                ("x", "y", self.x, self.y, index[:, :, h], f"z = {self.z[h]:.2f} m")
                for h in heights
            ],
        ]
        if len(self.z) == 1:
            slices = [("x", "y", self.x, self.y, index[:, :, 0], f"z = {self.z[0]:.2f} m")]
        columns = min(3, len(slices))
        rows = -(-len(slices) // columns)
        figure, panels = plt.subplots(
            rows, columns, figsize=(4.2 * columns, 3.8 * rows), squeeze=False, layout="constrained"
        )
        half = 0.5 * self.grid
        for axes, (across, up, first, second, values, where) in zip(
            panels.flat, slices, strict=False
        ):
            image = axes.imshow(
                values.T,
                origin="lower",
                extent=(first[0] - half, first[-1] + half, second[0] - half, second[-1] + half),
                vmin=0.0,
                vmax=1.0,
                cmap="viridis",
                interpolation="nearest",
            )
            axes.set(xlabel=f"{across} [m]", ylabel=f"{up} [m]", title=where)
        for axes in panels.flat[len(slices) :]:
            axes.axis("off")
        figure.colorbar(image, ax=panels, label="reachability index", shrink=0.8)
        orientations = (
            f"{len(self.orientations)} orientations"
            if len(self.orientations)
            else ("positions alone")
        )
        figure.suptitle(
            f"{self.robot}: {self.kind} {self.frame!r}, grid {self.grid:g} m, {orientations}"
        )
        figure.savefig(path, dpi=90)
        plt.close(figure)


ARRAYS = ("x", "y", "z", "orientations", "reached", "within", "base")
FIELDS = ("robot", "frame", "kind", "grid", "reach", "seconds", *ARRAYS)


def reachability_map(
    robot: str | os.PathLike[str] | mujoco.MjModel,
    frame: str,
    *,
    kind: Literal["site", "body", "geom"] | None = None,
    grid: float = 0.05,
    orientations: int = 50,
    seed: int = 0,
    threads: int | None = None,
    ray: bool = False,
    address: str | None = None,
    progress: Progress | None = None,
    **solve_options: Any,
) -> ReachMap:
    """Map where a fixed-base arm's ``frame`` reaches, and in how many orientations.

    The workspace is the box of the frame's positions over :data:`FK_SAMPLES` random
    configurations (see :func:`sampled_box`), cut into voxels of edge ``grid`` aligned on the
    base, the anchor of the first joint on the chain to the frame. Each voxel whose centre lies
    within the chain's length of the base (the sum of its links, which no configuration can
    exceed) is solved for every one of ``orientations`` orientations (:func:`orientation_set`) by
    :func:`qpik.solve_many`: a :class:`PoseTask` on the frame under a
    :class:`JointPositionLimit`, from the robot's start configuration, with
    :data:`SOLVE_OPTIONS` unless ``solve_options`` says otherwise, each solve's restarts seeded
    by its own number drawn from ``seed``. ``orientations=0`` maps positions alone (the task's
    orientation cost 0). :func:`plan_map` and :func:`solve_map` are its two halves: the checks
    and the grid, then the solves.

    Args:
        robot: A bundled robot's name, a robot file, or a model.
        frame: The frame to map; ``kind`` None looks for a site, then a body, then a geom.
        grid: Voxel edge [m].
        orientations: Orientations per voxel.
        seed: Seed of the workspace's sampling and of the solves' restarts.
        threads: Threads of the local batch (None: :func:`qpik.solve_many`'s default).
        ray: Solve over a Ray cluster with :func:`qpik.distributed.solve_many`, at
            ``address`` (None: the one this process is connected to, else a new local one).
        progress: Called as the solves go (see :data:`Progress`), or None.

    Raises:
        UnknownRobot: if ``robot`` is neither bundled nor a readable file.
        InvalidFrame: if the model has no such frame.
        InvalidParameter: if ``grid`` is not positive or gives more than :data:`MAX_VOXELS`
            voxels within reach (the message says how many, and a grid that fits), or the
            chain to the frame holds a free joint or an unlimited slide (no fixed base).
        MissingDependency: with ``ray``, if Ray is not installed.
        ChunkFailed: with ``ray``, if a chunk of solves failed.
    """
    plan = plan_map(robot, frame, kind=kind, grid=grid, orientations=orientations, seed=seed)
    return solve_map(
        plan, threads=threads, ray=ray, address=address, progress=progress, **solve_options
    )


class MapPlan(NamedTuple):
    """A map's grid and poses, checked, before any solve (:func:`plan_map`)."""

    model: mujoco.MjModel
    robot: str
    frame: str
    kind: Literal["site", "body", "geom"]
    grid: float
    axes: tuple[np.ndarray, np.ndarray, np.ndarray]
    within: np.ndarray
    base: np.ndarray
    reach: float
    orientations: np.ndarray
    targets: np.ndarray
    seeds: np.ndarray


def plan_map(
    robot: str | os.PathLike[str] | mujoco.MjModel,
    frame: str,
    *,
    kind: Literal["site", "body", "geom"] | None = None,
    grid: float = 0.05,
    orientations: int = 50,
    seed: int = 0,
) -> MapPlan:
    """The first half of :func:`reachability_map`: its checks (it raises the same errors but
    Ray's), the grid, and the poses to solve, ``len(plan.targets)`` of them."""
    model = robot if isinstance(robot, mujoco.MjModel) else load_robot(robot)
    grid = positive(grid, "grid")
    count(orientations, "orientations")
    seed = random_seed(seed) or 0  # None: 0, repeatable
    kind = frame_kind(model, frame) if kind is None else kind
    frame_id(model, frame, kind)
    base, reach = chain_reach(model, frame, kind)
    low, high = sampled_box(model, frame, kind, np.random.default_rng(seed))
    x, y, z = (
        voxel_centres(c, max(lo, c - reach), min(hi, c + reach), grid)
        for c, lo, hi in zip(base, low, high, strict=True)
    )
    boxed = len(x) * len(y) * len(z)
    if boxed > 8 * MAX_VOXELS:  # counted before the voxels' centres take memory
        raise too_many_voxels(grid, boxed, "in the workspace's box")
    centres = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1)
    within = np.linalg.norm(centres - base, axis=-1) <= reach
    if within.sum() > MAX_VOXELS:
        raise too_many_voxels(grid, int(within.sum()), "within reach")
    rotations = orientation_set(orientations)
    targets = pose_targets(centres[within], rotations)
    seeds = np.random.SeedSequence(seed).generate_state(len(targets)).astype(np.int64)
    label = "model" if isinstance(robot, mujoco.MjModel) else str(robot)
    return MapPlan(
        model, label, frame, kind, grid, (x, y, z), within, base, reach, rotations, targets, seeds
    )


def solve_map(
    plan: MapPlan,
    *,
    threads: int | None = None,
    ray: bool = False,
    address: str | None = None,
    progress: Progress | None = None,
    **solve_options: Any,
) -> ReachMap:
    """The second half of :func:`reachability_map`: the solves of ``plan``, and the map."""
    config = Configuration(plan.model)
    task = PoseTask(plan.frame, plan.kind, orientation_cost=1.0 if len(plan.orientations) else 0)
    limits = [JointPositionLimit(plan.model)]
    options = {**SOLVE_OPTIONS, **solve_options}
    started = time.perf_counter()
    if ray:
        from .. import distributed

        converged = (
            distributed.solve_many(
                config,
                [task],
                {task: plan.targets},
                limits,
                seeds=plan.seeds,
                address=address,
                progress=progress,
                **options,
            )
            .result()
            .converged
        )
    else:
        converged = local_solves(
            config, task, plan.targets, limits, plan.seeds, threads, progress, options
        )
    seconds = time.perf_counter() - started
    reached = np.zeros((*plan.within.shape, max(len(plan.orientations), 1)), dtype=bool)
    reached[plan.within] = converged.reshape(int(plan.within.sum()), -1)
    return ReachMap(
        robot=plan.robot,
        frame=plan.frame,
        kind=plan.kind,
        grid=plan.grid,
        x=read_only(plan.axes[0]),
        y=read_only(plan.axes[1]),
        z=read_only(plan.axes[2]),
        orientations=read_only(plan.orientations),
        reached=read_only(reached),
        within=read_only(plan.within),
        base=read_only(plan.base),
        reach=plan.reach,
        seconds=seconds,
    )


def too_many_voxels(grid: float, voxels: int, where: str) -> InvalidParameter:
    """The error for a ``grid`` that gives ``voxels`` voxels ``where``, with the grid that
    gives :data:`MAX_VOXELS` (voxels go as grid⁻³), rounded up to the millimetre."""
    coarser = math.ceil(grid * (voxels / MAX_VOXELS) ** (1 / 3) * 1000) / 1000
    return InvalidParameter(
        f"grid {grid:g} m gives {voxels} voxels {where}, more than {MAX_VOXELS}: "
        f"use a grid of {coarser:g} m or more"
    )


def local_solves(
    config: Configuration,
    task: PoseTask,
    targets: np.ndarray,
    limits: list[JointPositionLimit],
    seeds: np.ndarray,
    threads: int | None,
    progress: Progress | None,
    options: dict[str, Any],
) -> np.ndarray:
    """``(N,)`` whether each target was reached, by :func:`qpik.solve_many` in chunks of
    :data:`CHUNK`, with ``progress`` after each."""
    from ..batch import solve_many

    converged = np.zeros(len(targets), dtype=bool)
    for start in range(0, len(targets), CHUNK):
        stop = min(start + CHUNK, len(targets))
        chunk: dict[Task, np.ndarray] = {task: targets[start:stop]}
        solution = solve_many(
            config, [task], chunk, limits, seeds=seeds[start:stop], threads=threads, **options
        )
        converged[start:stop] = solution.converged
        if progress is not None:
            progress(stop, len(targets))
    return converged


def frame_kind(model: mujoco.MjModel, frame: str) -> Literal["site", "body", "geom"]:
    """The kind of the frame called ``frame``: a site, else a body, else a geom.

    Raises:
        InvalidFrame: if the model has none of them by that name; the message lists its sites
            and bodies.
    """
    kinds: tuple[Literal["site", "body", "geom"], ...] = ("site", "body", "geom")
    for kind in kinds:
        if isinstance(frame, str) and mujoco.mj_name2id(model, OBJECT_TYPES[kind], frame) >= 0:
            return kind
    sites = [model.site(i).name for i in range(model.nsite)]
    bodies = [model.body(i).name for i in range(1, model.nbody)]
    raise InvalidFrame(
        str(frame), "site, body or geom", (n for n in sites + bodies if n), "sites and bodies"
    )


def chain_reach(model: mujoco.MjModel, frame: str, kind: str) -> tuple[np.ndarray, float]:
    """The base of the chain to the frame (its first joint's anchor, ``(3,)`` [m]) and the
    chain's length: the distances between successive joint anchors and from the last to the
    frame, at ``qpos0``, plus each slide's longest travel from there. Each anchor is fixed in
    the body of the joint before it, so no configuration puts the frame farther from the base.

    Raises:
        InvalidParameter: if the chain holds a free joint or a slide without a range, or no
            joint at all.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    index = frame_id(model, frame, kind)
    body = {"site": model.site_bodyid, "geom": model.geom_bodyid}.get(kind, None)
    body_id = int(body[index]) if body is not None else index
    frame_position = {"site": data.site_xpos, "geom": data.geom_xpos, "body": data.xpos}[kind]
    joints: list[int] = []
    while body_id > 0:
        start, number = model.body_jntadr[body_id], model.body_jntnum[body_id]
        joints = [*range(start, start + number), *joints]
        body_id = int(model.body_parentid[body_id])
    if not joints:
        raise InvalidParameter(f"no joint moves {kind} {frame!r}: there is nothing to map")
    points = [data.xanchor[j] for j in joints] + [frame_position[index]]
    reach = sum(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(points))
    for j in joints:
        name = model.joint(j).name or f"joint {j}"
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            raise InvalidParameter(
                f"a reachability map needs a fixed base: {name} on the chain to {frame!r} is a "
                "free joint"
            )
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
            if not model.jnt_limited[j]:
                raise InvalidParameter(
                    f"a reachability map needs a bounded workspace: the slide {name} on the "
                    f"chain to {frame!r} has no range"
                )
            low, high = model.jnt_range[j] - model.qpos0[model.jnt_qposadr[j]]
            reach += max(abs(low), abs(high))
    return np.array(points[0]), reach


def sampled_box(
    model: mujoco.MjModel, frame: str, kind: str, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """The box ``(low, high)`` [m] of the frame's positions over :data:`FK_SAMPLES`
    configurations drawn uniformly: hinges and slides within their ranges (an unlimited hinge
    over a turn), ball joints over all orientations; widened by :data:`BOX_MARGIN` of its
    extent."""
    config = Configuration(model)
    samples = np.tile(config.q, (FK_SAMPLES, 1))
    for j in range(model.njnt):
        address, joint = model.jnt_qposadr[j], model.jnt_type[j]
        if joint == mujoco.mjtJoint.mjJNT_BALL:
            quaternions = rng.standard_normal((FK_SAMPLES, 4))
            samples[:, address : address + 4] = quaternions / np.linalg.norm(
                quaternions, axis=1, keepdims=True
            )
        elif joint != mujoco.mjtJoint.mjJNT_FREE and model.jnt_limited[j]:
            low, high = model.jnt_range[j]
            samples[:, address] = rng.uniform(float(low), float(high), size=FK_SAMPLES)
        elif joint == mujoco.mjtJoint.mjJNT_HINGE:
            samples[:, address] = rng.uniform(-np.pi, np.pi, size=FK_SAMPLES)
    positions = np.empty((FK_SAMPLES, 3))
    for sample, q in enumerate(samples):
        config.update(q)
        positions[sample] = config.frame_pose(frame, kind)[:3, 3]  # type: ignore[arg-type]
    low, high = positions.min(axis=0), positions.max(axis=0)
    margin = BOX_MARGIN * (high - low)
    return low - margin, high + margin


def voxel_centres(base: float, low: float, high: float, grid: float) -> np.ndarray:
    """Centres ``base + k grid`` of the voxels whose cell meets ``[low, high]``."""
    first = math.ceil((low - base) / grid - 0.5 - 1e-9)
    last = math.floor((high - base) / grid + 0.5 + 1e-9)
    return base + grid * np.arange(first, last + 1)


def pose_targets(points: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
    """``(V * max(K, 1), 4, 4)`` poses: each of the ``V`` points ``(V, 3)`` in each of the
    ``K`` orientations (the identity for ``K = 0``), the point's orientations consecutive."""
    rotations = np.tile(np.eye(3), (max(len(quaternions), 1), 1, 1))
    for k, quaternion in enumerate(quaternions):
        mujoco.mju_quat2Mat(rotations[k].reshape(9), quaternion)
    targets = np.tile(np.eye(4), (len(points), len(rotations), 1, 1))
    targets[:, :, :3, :3] = rotations
    targets[:, :, :3, 3] = points[:, None, :]
    return targets.reshape(-1, 4, 4)
