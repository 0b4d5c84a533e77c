"""Pictures of a run: offscreen frames of a trajectory (:func:`render`), written as a GIF or MP4
(:func:`save_video`).

Rendering needs an OpenGL backend. Without a display, choose one before Python starts:
``MUJOCO_GL=egl`` (a GPU's or Mesa's EGL) or ``MUJOCO_GL=osmesa`` (software, libOSMesa).
"""

from __future__ import annotations

import contextlib
import copy
import math
import os
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt

from . import se3
from ._util.output import check_output
from ._util.validate import finite_array, positive, scalar
from .exceptions import InvalidParameter, InvalidShape, MissingDependency, RenderingUnavailable
from .tasks.pose import PoseTask
from .tasks.task import Task

VIDEO_FORMATS = (".gif", ".mp4")
"""File name endings :func:`save_video` writes."""

RENDER_EXTRA = 'pip install "qpik[render]"'

_AXIS_COLORS = np.array([[0.9, 0.1, 0.1, 1], [0.1, 0.8, 0.1, 1], [0.15, 0.3, 1.0, 1]], np.float32)
_TARGET_COLOR = np.array([1.0, 0.55, 0.0, 0.6], np.float32)
_FRAMING_SAMPLES = 60
"""Configurations of a trajectory looked at to place the camera."""


class Target(NamedTuple):
    """A target drawn in the pictures: a sphere at ``transform[:3, 3]``, with the frame's axes
    (x red, y green, z blue) where ``axes`` is true."""

    transform: np.ndarray
    axes: bool


def render(
    model: mujoco.MjModel,
    trajectory: npt.ArrayLike,
    targets: Sequence[Task | npt.ArrayLike] = (),
    *,
    width: int = 320,
    height: int = 240,
    azimuth: float = 135.0,
    elevation: float = -25.0,
) -> list[np.ndarray]:
    """Pictures of the robot at each configuration of a trajectory, from one camera.

    The camera looks at the centre of everything the trajectory moves through (the robot's
    geoms at up to 60 of its configurations, and the targets) from far enough away to see all of
    it, so a mobile base stays in view.

    Args:
        model: The robot.
        trajectory: Configurations ``(n, nq)``, e.g. :attr:`SolveResult.trajectory`.
        targets: Poses to draw, each a 4x4 transform (drawn with its axes) or a task: a
            :class:`PoseTask`'s target is drawn (with its axes only if the task has an
            orientation cost), other tasks are left out, so a run's task list can be given.
        width: Picture width [pixels].
        height: Picture height [pixels].
        azimuth: Camera azimuth [deg] about the world z axis.
        elevation: Camera elevation [deg], negative looking down.

    Returns:
        One RGB picture ``(height, width, 3)`` of dtype uint8 per configuration.

    Raises:
        InvalidShape: if the trajectory is not ``(n, nq)`` or a target is not 4x4.
        NonFiniteValue: if the trajectory, a target or an angle holds NaN or infinity.
        InvalidTarget: if a 4x4 target is not a rigid transform.
        InvalidParameter: if the size is not a positive whole number of pixels, or a pose task
            has no target yet.
        RenderingUnavailable: if no OpenGL backend works; the message says how to choose one.
    """
    configurations = _trajectory(model, trajectory)
    drawn = [
        _target(target, f"targets[{i}]")
        for i, target in enumerate(targets)
        if isinstance(target, PoseTask) or not isinstance(target, Task)
    ]
    for value, name in ((width, "width"), (height, "height")):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidParameter(f"{name} must be a whole number of pixels >= 1, got {value!r}")
    view = scalar(azimuth, "azimuth"), scalar(elevation, "elevation")
    data = mujoco.MjData(model)
    camera = _framing_camera(model, data, configurations, drawn, *view)
    frames = []
    with _renderer(model, width, height) as renderer:
        for q in configurations:
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            renderer.update_scene(data, camera)
            _draw_targets(renderer.scene, drawn, camera.distance)
            frames.append(renderer.render())
    return frames


def save_video(
    frames: Sequence[npt.ArrayLike], path: str | os.PathLike[str], fps: float = 20.0
) -> Path:
    """Write pictures as an animated GIF (looping, with Pillow) or an MP4 (H.264, with
    imageio-ffmpeg), chosen by the file name's ending.

    Args:
        frames: RGB pictures, all ``(height, width, 3)`` uint8, as :func:`render` returns them.
        path: Where to write, ending in ``.gif`` or ``.mp4``.
        fps: Pictures per second [1/s].

    Returns:
        The path written.

    Raises:
        InvalidOutput: if the ending is neither, or the folder is missing or read-only.
        InvalidShape: if there are no frames or they are not all the same RGB shape.
        MissingDependency: if the writer's package is missing (``pip install "qpik[render]"``).
    """
    path = check_video_path(path)
    rate = positive(fps, "fps")
    pictures = [np.asarray(frame) for frame in frames]
    if not pictures:
        raise InvalidShape("frames must hold at least one picture, got none")
    shape = pictures[0].shape
    for i, picture in enumerate(pictures):
        if picture.shape != shape or len(shape) != 3 or shape[2] != 3 or picture.dtype != np.uint8:
            raise InvalidShape(
                f"frames must all be (height, width, 3) uint8 pictures of one size; frames[{i}] "
                f"is {picture.shape} {picture.dtype}, frames[0] {shape}"
            )
    if path.suffix.lower() == ".gif":
        _write_gif(pictures, path, rate)
    else:
        _write_mp4(pictures, path, rate)
    return path


def save_run_video(
    model: mujoco.MjModel,
    trajectory: npt.ArrayLike,
    targets: Sequence[Task | npt.ArrayLike],
    path: str | os.PathLike[str],
    *,
    fps: float = 20.0,
    max_frames: int = 120,
    hold: float = 1.0,
    width: int = 320,
    height: int = 240,
) -> Path:
    """Render a run and write it as a video: every configuration, or ``max_frames`` of them
    evenly spaced for a long run, then the last one held for ``hold`` [s].

    This is what ``qpik run --render`` and ``qpik compare --render`` write.

    Raises:
        The errors of :func:`render` and :func:`save_video`.
    """
    configurations = _trajectory(model, trajectory)
    count = len(configurations)
    shown = np.unique(np.linspace(0, count - 1, min(count, max(max_frames, 2))).round().astype(int))
    frames = render(model, configurations[shown], targets, width=width, height=height)
    frames += [frames[-1]] * round(hold * fps)
    return save_video(frames, path, fps)


def check_video_path(path: str | os.PathLike[str]) -> Path:
    """Check that a video can be written at ``path``: a known ending, an existing writable
    folder, and the writer's package installed.

    Raises:
        InvalidOutput: if the ending is not ``.gif`` or ``.mp4``, or the folder is missing or
            read-only.
        MissingDependency: if Pillow (GIF) or imageio-ffmpeg (MP4) is not installed.
    """
    checked = check_output(path, VIDEO_FORMATS, "video")
    if checked.suffix.lower() == ".gif":
        _import_pillow()
    else:
        _import_ffmpeg()
    return checked


def check_rendering(model: mujoco.MjModel) -> None:
    """Check that offscreen rendering works here, by opening (and closing) a tiny renderer.

    Raises:
        RenderingUnavailable: naming the backend that failed and the ``MUJOCO_GL`` choices.
    """
    with _renderer(model, 8, 8):
        pass


@contextlib.contextmanager
def _renderer(model: mujoco.MjModel, width: int, height: int) -> Iterator[mujoco.Renderer]:
    visual = model.vis.global_
    if width > visual.offwidth or height > visual.offheight:
        model = copy.deepcopy(model)  # the offscreen buffer is sized from the model
        model.vis.global_.offwidth = max(width, visual.offwidth)
        model.vis.global_.offheight = max(height, visual.offheight)
    chosen = os.environ.get("MUJOCO_GL", "")
    backend = f"MUJOCO_GL={chosen}" if chosen else "MUJOCO_GL unset (glfw, which needs a display)"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # glfw warns before the failure we report
            renderer = mujoco.Renderer(model, height, width)
    except Exception as error:  # each backend fails its own way: FatalError, ImportError, ...
        raise RenderingUnavailable(
            f"offscreen rendering failed with {backend}: {error}; set MUJOCO_GL=egl "
            "(GPU or Mesa EGL) or MUJOCO_GL=osmesa (software, libosmesa6) before starting Python"
        ) from error
    try:
        yield renderer
    finally:
        renderer.close()


def _trajectory(model: mujoco.MjModel, trajectory: npt.ArrayLike) -> np.ndarray:
    array = np.asarray(trajectory, dtype=float)
    if array.ndim != 2 or array.shape[0] < 1:
        raise InvalidShape(
            f"trajectory must have shape (n, {model.nq}) with n >= 1, got shape {array.shape}"
        )
    return finite_array(array, "trajectory", (array.shape[0], model.nq))


def _target(target: Task | npt.ArrayLike, name: str) -> Target:
    if isinstance(target, PoseTask):
        transform = target.transform_target_to_world
        if transform is None:
            raise InvalidParameter(f"{name}: the PoseTask on {target.frame!r} has no target yet")
        return Target(np.array(transform), target.has_orientation)
    if isinstance(target, Task):
        raise InvalidParameter(f"{name}: only a PoseTask has a pose to draw, got {target!r}")
    return Target(se3.transform(target, name), True)


def _framing_camera(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    trajectory: np.ndarray,
    targets: Sequence[Target],
    azimuth: float,
    elevation: float,
) -> mujoco.MjvCamera:
    """A free camera that sees every moving geom at sampled configurations, and the targets."""
    moving = (model.geom_bodyid != 0) & (model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE)
    radius = model.geom_rbound[moving]
    low, high = np.full(3, np.inf), np.full(3, -np.inf)
    samples = np.unique(np.linspace(0, len(trajectory) - 1, _FRAMING_SAMPLES).astype(int))
    for q in trajectory[samples]:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        points = data.geom_xpos[moving]
        low = np.minimum(low, (points - radius[:, None]).min(axis=0, initial=np.inf))
        high = np.maximum(high, (points + radius[:, None]).max(axis=0, initial=-np.inf))
    for target in targets:
        low = np.minimum(low, target.transform[:3, 3])
        high = np.maximum(high, target.transform[:3, 3])
    if not np.all(np.isfinite(low)):  # nothing moves and no targets: the model's own extent
        low = model.stat.center - model.stat.extent
        high = model.stat.center + model.stat.extent
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (low + high) / 2
    half_extent = max(float(np.linalg.norm(high - low)) / 2, 1e-3)
    camera.distance = 0.9 * half_extent / math.sin(math.radians(model.vis.global_.fovy) / 2)
    camera.azimuth = azimuth
    camera.elevation = elevation
    return camera


def _draw_targets(scene: mujoco.MjvScene, targets: Sequence[Target], distance: float) -> None:
    """Add each target to the scene: a sphere, and its axes as three capsules."""
    length = 0.06 * distance
    needed = sum(4 if target.axes else 1 for target in targets)
    if scene.ngeom + needed > scene.maxgeom:
        return  # a scene this full has no room for markers; the robot matters more
    identity = np.eye(3).reshape(9)
    for target in targets:
        origin = target.transform[:3, 3]
        geom = scene.geoms[scene.ngeom]
        size = np.array([length / 5, 0.0, 0.0])
        mujoco.mjv_initGeom(
            geom, mujoco.mjtGeom.mjGEOM_SPHERE, size, origin, identity, _TARGET_COLOR
        )
        scene.ngeom += 1
        if not target.axes:
            continue
        for axis in range(3):
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(
                geom,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                np.zeros(3),
                origin,
                identity,
                _AXIS_COLORS[axis],
            )
            tip = origin + length * target.transform[:3, axis]
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, length / 14, origin, tip)
            scene.ngeom += 1


def _import_pillow() -> Any:
    try:
        from PIL import Image
    except ImportError as missing:
        raise MissingDependency(f"writing a GIF needs Pillow: {RENDER_EXTRA}") from missing
    return Image


def _import_ffmpeg() -> Any:
    try:
        import imageio_ffmpeg
    except ImportError as missing:
        raise MissingDependency(f"writing an MP4 needs imageio-ffmpeg: {RENDER_EXTRA}") from missing
    return imageio_ffmpeg


def _write_gif(pictures: Sequence[np.ndarray], path: Path, fps: float) -> None:
    image = _import_pillow()
    palette = [
        image.fromarray(p).quantize(colors=256, method=image.Quantize.MEDIANCUT) for p in pictures
    ]
    palette[0].save(
        path,
        save_all=True,
        append_images=palette[1:],
        duration=max(round(1000 / fps), 20),
        loop=0,
        optimize=True,
    )


def _write_mp4(pictures: Sequence[np.ndarray], path: Path, fps: float) -> None:
    ffmpeg = _import_ffmpeg()
    height, width = pictures[0].shape[:2]
    writer = ffmpeg.write_frames(str(path), (width, height), fps=fps, macro_block_size=2)
    writer.send(None)
    try:
        for picture in pictures:
            writer.send(np.ascontiguousarray(picture))
    finally:
        writer.close()
