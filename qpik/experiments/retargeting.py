"""``qpik retarget``: human clips onto a robot, one output per clip, a metrics table and CSV."""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..exceptions import InvalidOutput, QpikError
from ..render import check_rendering, check_video_path, render, save_video
from ..retarget.mapping import load_mapping
from ..retarget.motion import Motion
from ..retarget.retargeter import Retargeter
from ..retarget.robot_motion import RobotMotion
from ..retarget.sources import load_motion
from ..robots import load_robot
from .progress import ProgressBar

COLUMNS = (
    ("clip", "", "{}"),
    ("frames", "", "{:d}"),
    ("position_error_mean", "mm", "{:.1f}"),
    ("position_error_max", "mm", "{:.1f}"),
    ("floor_penetration", "mm", "{:.2f}"),
    ("skating_frames", "%", "{:.1f}"),
    ("self_penetration", "mm", "{:.2f}"),
    ("range_excess", "rad", "{:.1e}"),
    ("speed_excess", "rad/s", "{:.1e}"),
    ("frames_per_second", "1/s", "{:.0f}"),
)
"""The printed table's columns: a :class:`qpik.retarget.Metrics` field (or the clip), its unit
and format; millimetres and percentages are scaled from the metrics' metres and fractions."""
SCALES = {"mm": 1000.0, "%": 100.0}


@dataclass(frozen=True)
class Job:
    """One clip to retarget: everything a worker needs, picklable (names and paths only).

    Attributes:
        clip: The clip's path.
        robot: A bundled robot's name or a model's path.
        mapping: A bundled mapping's name or its path.
        fps: The rate to resample to, or None.
        out: The output folder.
        render: Whether to write a side-by-side GIF.
    """

    clip: str
    robot: str
    mapping: str
    fps: float | None
    out: str
    render: bool


def add_parser(commands: Any) -> None:
    """The ``retarget`` subcommand's arguments."""
    retarget = commands.add_parser(
        "retarget", help="retarget human clips (DeepMimic .txt, .bvh, .npz) onto a robot"
    )
    retarget.add_argument("clips", nargs="+", help="motion files")
    retarget.add_argument("--robot", required=True, help="a bundled robot's name, or MJCF/URDF")
    retarget.add_argument(
        "--map", required=True, help="a bundled mapping's name, or a GMR JSON or TOML mapping"
    )
    retarget.add_argument("--out", required=True, type=Path, help="the output folder")
    retarget.add_argument("--fps", type=float, help="resample every clip to this rate [1/s]")
    retarget.add_argument(
        "--ray", action="store_true", help="run the clips as tasks on a Ray cluster (qpik[ray])"
    )
    retarget.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        help="draw a progress bar on stderr (default: only when stderr is a terminal)",
    )
    retarget.add_argument(
        "--render",
        action="store_true",
        help="also write CLIP.gif: the source keypoints beside the robot (qpik[render])",
    )


def check(args: argparse.Namespace) -> list[Job]:
    """The jobs of a ``retarget`` command line, after checking the robot, the mapping, the
    output folder and, for ``--render``, that rendering works (a :class:`QpikError` for bad
    input, before anything runs)."""
    model = load_robot(args.robot)
    mapping = load_mapping(args.map)
    mapping.check_model(model)
    out = Path(args.out)
    if not out.is_dir():
        raise InvalidOutput(f"--out {str(out)!r} is not a folder; create it first")
    if args.render:
        check_video_path(out / "clip.gif")
        check_rendering(model)
    if args.fps is not None and not (math.isfinite(args.fps) and args.fps > 0):
        raise InvalidOutput(f"--fps must be a positive number, got {args.fps}")
    return [
        Job(str(clip), args.robot, args.map, args.fps, str(out), bool(args.render))
        for clip in args.clips
    ]


def retarget_clip(job: Job) -> dict[str, Any]:
    """Retarget one clip, write ``OUT/CLIP.npz`` (and ``OUT/CLIP.gif``); its table row, or
    ``{"clip": ..., "error": message}`` where the clip could not be read or retargeted."""
    name = Path(job.clip).stem
    try:
        model = load_robot(job.robot)
        mapping = load_mapping(job.mapping)
        motion = load_motion(job.clip)
        retargeter = Retargeter(model, mapping, fps=job.fps)
        robot = retargeter.run(motion)
        robot.save(Path(job.out) / f"{name}.npz")
        if job.render:
            source = mapping.scaled(motion if job.fps is None else motion.resample(job.fps))
            save_side_by_side(model, robot, source, Path(job.out) / f"{name}.gif")
    except (QpikError, OSError) as error:
        return {"clip": name, "error": f"{type(error).__name__}: {error}"}
    return {"clip": name, **(robot.metrics.as_dict() if robot.metrics else {})}


def run(args: argparse.Namespace, bar: ProgressBar | None) -> int:
    """Run the command: 0 when every clip was retargeted, 1 when any failed (each reported by
    name on stderr, the others finished), 2 for bad input."""
    try:
        jobs = check(args)
    except QpikError as error:
        print(f"qpik: error: {error}", file=sys.stderr)
        return 2
    if args.ray:
        try:
            rows = ray_map(jobs)
        except QpikError as error:
            print(f"qpik: error: {error}", file=sys.stderr)
            return 2
    else:
        rows = []
        for k, job in enumerate(jobs):
            if bar is not None:
                bar.start(Path(job.clip).stem)(k, (math.nan, math.nan))
            rows.append(retarget_clip(job))
        if bar is not None:
            bar.finish()
    failed = [row for row in rows if "error" in row]
    for row in failed:
        print(f"qpik: retarget failed for {row['clip']}: {row['error']}", file=sys.stderr)
    done = [row for row in rows if "error" not in row]
    print(table(done))
    write_csv(done, Path(args.out) / "metrics.csv")
    return 1 if failed else 0


def ray_map(jobs: Sequence[Job]) -> list[dict[str, Any]]:
    """Each job's row, retargeted as one Ray task each (``qpik[ray]``), in the jobs' order: the
    same rows as the serial run but for the frames per second."""
    from ..distributed import connect, import_ray

    ray = import_ray()
    connect(ray, None)
    task = ray.remote(retarget_clip)
    return list(ray.get([task.remote(job) for job in jobs]))


def table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as an aligned text table, in the units of :data:`COLUMNS`."""
    header = [f"{name} [{unit}]" if unit else name for name, unit, _ in COLUMNS]
    lines = [header] + [[_cell(row, column) for column in COLUMNS] for row in rows]
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    return "\n".join(
        "  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in lines
    )


def _cell(row: dict[str, Any], column: tuple[str, str, str]) -> str:
    name, unit, form = column
    value = row.get(name)
    if value is None:
        return "-"
    return form.format(value * SCALES[unit] if unit in SCALES else value)


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """The rows with every metric in its own unit (:attr:`qpik.retarget.Metrics.UNITS`)."""
    with path.open("w", newline="") as stream:
        fields = list(dict.fromkeys(key for row in rows for key in row)) or ["clip"]
        writer = csv.DictWriter(stream, fields)
        writer.writeheader()
        writer.writerows(rows)


def save_side_by_side(
    model: mujoco.MjModel, robot: RobotMotion, source: Motion, path: Path, width: int = 320
) -> Path:
    """A GIF or MP4 of the source's keypoints (spheres, from the same camera angle) beside the
    robot, frame for frame, at the robot motion's rate."""
    skeleton = keypoint_model(source)
    pictures = render(skeleton, keypoint_qpos(source), width=width, height=width * 3 // 4)
    robots = render(model, robot.qpos, width=width, height=width * 3 // 4)
    both = [np.hstack([a, b]) for a, b in zip(pictures, robots, strict=True)]
    return save_video(both, path, fps=min(robot.fps, 30.0))


def keypoint_model(motion: Motion) -> mujoco.MjModel:
    """A model of one free sphere per keypoint, over a floor, to render a motion with."""
    bodies = "".join(
        f'<body name="{name}"><freejoint/><geom type="sphere" size="0.03" '
        f'rgba="0.9 0.5 0.2 1" contype="0" conaffinity="0"/></body>'
        for name in motion.names
    )
    return mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><light pos="0 0 3" dir="0 0 -1" directional="true"/>'
        '<geom type="plane" size="5 5 0.01" rgba="0.3 0.3 0.3 1"/>'
        f"{bodies}</worldbody></mujoco>"
    )


def keypoint_qpos(motion: Motion) -> np.ndarray:
    """The keypoint model's configurations ``(T, 7 K)``: each sphere at its keypoint."""
    qpos = np.zeros((motion.frames, len(motion.names), 7))
    qpos[..., :3] = motion.positions
    qpos[..., 3] = 1.0
    return qpos.reshape(motion.frames, -1)
