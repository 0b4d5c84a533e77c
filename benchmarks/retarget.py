"""The retargeting goals on pybullet_data's DeepMimic clips with the bundled mapping
(``deepmimic_to_humanoid``): qpik's Retargeter against a GMR-style mink loop on the same
mapping, clip by clip.

Per clip, from :func:`qpik.retarget.metrics` on both outputs: the mean and worst keypoint error
(mapped bodies against their scaled targets; also the mean over the frames where neither robot
puts a geom more than 10 mm below the floor, where both poses are feasible), the worst floor
penetration (any geom), the share of source-contact foot-frames whose sole moves faster than
0.3 m/s, the deepest arm into the torso or legs, the joint range and speed excess, and frames/s
of the frame loop (qpik: after the first frame, whose global solve is reported apart; mink:
every frame). The GMR-style loop is GMR's: per frame, stage 1's tasks then stage 2's, each
``mink.solve_ik`` (daqp, damping 0.5, ``ConfigurationLimit``, dt the model's timestep) and an
integration, repeated while the task error falls by more than 0.001, at most 10 more times; no
floor, contacts or self-collision.

Then "start from frame k": each clip of at least 2 s run from frame ``k = fps / 2`` against the
full run, the largest distance of a mapped body between the two after 1 s; and one step of the
retargeting problem (the humanoid, the walk's targets) with and without the FloorLimit.

    python benchmarks/retarget.py            # every clip; writes docs/_generated/retarget.md
    python benchmarks/retarget.py --quick    # two clips, cut to 40 frames
"""

from __future__ import annotations

import argparse
import time

import mink
import mujoco
import numpy as np
from _common import add_out_option, interleaved, machine, median, progress, written

import qpik
from qpik.retarget import Retargeter, RobotMotion, deepmimic_clips, load_mapping, load_motion
from qpik.retarget import metrics as measure
from qpik.retarget.metrics import geom_lowest_points
from qpik.retarget.quality import FLOOR_TOLERANCE

QUICK_CLIPS = ("humanoid3d_walk", "humanoid3d_kick")
MINK_DAMPING = 0.5
MINK_ITERATIONS = 10


def mink_retarget(model, mapping, motion) -> tuple[np.ndarray, float]:
    """GMR's loop on mink: the configurations ``(T, nq)`` and frames/s."""
    configuration = mink.Configuration(model)
    configuration.update(qpik.Configuration(model).q)
    stages = []
    for table in mapping.tables:
        tasks = [
            mink.FrameTask(e.robot_body, "body", e.position_weight, e.rotation_weight)
            for e in table
        ]
        stages.append(tasks)
    scaled = mapping.scaled(motion)
    targets = [mapping.targets(scaled, stage) for stage in range(len(mapping.tables))]
    limits = [mink.ConfigurationLimit(model)]
    dt = model.opt.timestep
    qpos = np.empty((motion.frames, model.nq))
    start = time.perf_counter()
    for frame in range(motion.frames):
        for tasks, (positions, orientations) in zip(stages, targets, strict=True):
            for k, task in enumerate(tasks):
                rotation = mink.SO3(orientations[frame, k])
                task.set_target(
                    mink.SE3.from_rotation_and_translation(rotation, positions[frame, k])
                )

            def error(tasks: list = tasks) -> float:
                errors = [task.compute_error(configuration) for task in tasks]
                return float(np.linalg.norm(np.concatenate(errors)))

            before = error()
            for _ in range(MINK_ITERATIONS + 1):
                velocity = mink.solve_ik(
                    configuration, tasks, dt, "daqp", MINK_DAMPING, limits=limits
                )
                configuration.integrate_inplace(velocity, dt)
                after = error()
                if before - after <= 0.001:
                    break
                before = after
        qpos[frame] = configuration.q
    return qpos, motion.frames / (time.perf_counter() - start)


def rows_of(clips, quick: bool):
    model = qpik.load_robot("humanoid")
    mapping = load_mapping("deepmimic_to_humanoid")
    retargeter = Retargeter(model, mapping)
    rows = []
    for done, clip in enumerate(clips, 1):
        motion = load_motion(clip)
        if quick:
            motion = motion.slice(0, 40)
        ours = retargeter.run(motion)
        fps, first = retargeter.frames_per_second, retargeter.first_frame_time
        qpos, mink_fps = mink_retarget(model, mapping, motion)
        theirs = measure(RobotMotion.from_qpos(model, qpos, motion.fps), model, motion, mapping)
        errors, depths = frame_errors(model, mapping, motion, ours.qpos)
        mink_errors, mink_depths = frame_errors(model, mapping, motion, qpos)
        fair = (depths <= FLOOR_TOLERANCE) & (mink_depths <= FLOOR_TOLERANCE)
        feasible = (errors[fair], mink_errors[fair])
        rows.append((clip.stem, motion, ours.metrics, theirs, fps, first, mink_fps, ours, feasible))
        progress("clips", done, len(clips))
    return model, mapping, retargeter, rows


def frame_errors(model, mapping, motion, qpos) -> tuple[np.ndarray, np.ndarray]:
    """Per frame the mean keypoint error [m] (the mapped bodies with a position weight against
    their scaled targets, as :func:`qpik.retarget.metrics`) and the depth [m] of the lowest
    geom below the floor."""
    stage = len(mapping.tables) - 1
    targets, _ = mapping.targets(mapping.scaled(motion), stage)
    columns = [i for i, e in enumerate(mapping.tables[-1]) if e.position_weight > 0]
    bodies = [model.body(mapping.tables[-1][i].robot_body).id for i in columns]
    robot = (model.geom_bodyid != 0) & (model.geom_type != int(mujoco.mjtGeom.mjGEOM_PLANE))
    config = qpik.Configuration(model)
    errors, depths = np.empty(len(qpos)), np.empty(len(qpos))
    for frame, q in enumerate(qpos):
        config.update(q)
        gaps = config.data.xpos[bodies] - targets[frame, columns]
        errors[frame] = np.linalg.norm(gaps, axis=1).mean()
        depths[frame] = max(-geom_lowest_points(model, config.data)[robot].min(), 0.0)
    return errors, depths


def variant_error(model, mapping, clips, quick: bool, **options) -> float:
    """The frame-weighted mean keypoint error [mm] of the Retargeter with other options."""
    retargeter = Retargeter(model, mapping, **options)
    frames = errors = 0.0
    for clip in clips:
        motion = load_motion(clip)
        if quick:
            motion = motion.slice(0, 40)
        quality = retargeter.run(motion).metrics
        assert quality is not None
        frames += motion.frames
        errors += motion.frames * quality.position_error_mean
    return errors / frames * 1e3


def later_start(model, retargeter, motion, full) -> float | None:
    """The largest distance [m] of a mapped body between the run from frame fps/2 and the full
    run, 1 s after that frame; None for a clip shorter than 2 s."""
    if motion.frames / motion.fps < 2.0:
        return None
    k = round(motion.fps / 2)
    late = retargeter.run(motion.slice(k))
    settled = round(motion.fps)
    bodies = [model.body(task.frame).id for task in retargeter.tasks]
    config_a, config_b = qpik.Configuration(model), qpik.Configuration(model)
    worst = 0.0
    for frame in range(settled, late.frames):
        config_a.update(full.qpos[k + frame])
        config_b.update(late.qpos[frame])
        gap = config_a.data.xpos[bodies] - config_b.data.xpos[bodies]
        worst = max(worst, float(np.linalg.norm(gap, axis=1).max()))
    return worst


def floor_cost(model, mapping, repeats: int, calls: int) -> tuple[float, float]:
    """Median µs of one step of the retargeting tasks, without and with a FloorLimit."""
    motion = load_motion(next(c for c in deepmimic_clips() if c.stem == "humanoid3d_walk"))
    retargeter = Retargeter(model, mapping)
    targets = retargeter.targets(mapping.scaled(motion))
    tasks = list(retargeter.tasks)
    base = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    loops = {}
    for name, limits in (("without", base), ("with", [*base, qpik.FloorLimit(model)])):
        config = qpik.Configuration(model)
        for task, rows in targets.items():
            task.set_target(rows[5])

        def run(calls: int, config=config, limits=limits) -> None:
            for _ in range(calls):
                qpik.step(config, tasks, 1 / 60, limits, damping=1e-3)

        loops[name] = run
    times = interleaved(loops, repeats, calls)
    return median(times["without"]), median(times["with"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two clips of 40 frames")
    add_out_option(parser)
    args = parser.parse_args()
    clips = deepmimic_clips()
    if args.quick:
        clips = [c for c in clips if c.stem in QUICK_CLIPS]
    model, mapping, retargeter, rows = rows_of(clips, args.quick)
    starts = [later_start(model, retargeter, row[1], row[7]) for row in rows]
    hinges = {model.joint(j).name: 30.0 for j in range(1, model.njnt)}
    variants = {
        "with the humanoid's joint speed limits raised to 30 rad/s": {"max_velocity": hinges},
        "without the floor": {"floor": False},
        "without contacts": {"contacts": False},
        "with the stance held where it touched down (stance_speed=0)": {"stance_speed": 0.0},
        "without self-collision": {"self_collision": False},
        "without the shoulders' pull (shoulder_posture=0)": {"shoulder_posture": 0.0},
        "without floor, contacts, self-collision and smoothness, as the mink loop runs": {
            "floor": False,
            "contacts": False,
            "self_collision": False,
            "smoothness": 0.0,
        },
    }
    errors = {
        label: variant_error(model, mapping, clips, args.quick, **options)
        for label, options in variants.items()
    }
    without, with_floor = floor_cost(
        model, mapping, 3 if args.quick else 15, 100 if args.quick else 500
    )
    with written(__file__, args.out, full=not args.quick) as say:
        say(
            "qpik's Retargeter against a GMR-style mink loop, humanoid, bundled mapping; "
            f"{machine()}"
        )
        say()
        say(
            "| clip | frames | error mean / max [mm] (mink) | error, frames neither breaks "
            "the floor [mm] (mink) | floor [mm] (mink) | "
            "skating [%] (mink) | arm in body [mm] | range, speed excess | frames/s (mink) | "
            "first frame [ms] |"
        )
        say("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for name, motion, ours, theirs, fps, first, mink_fps, _, feasible in rows:
            say(
                f"| {name} | {motion.frames} | {ours.position_error_mean * 1e3:.1f} / "
                f"{ours.position_error_max * 1e3:.0f} ({theirs.position_error_mean * 1e3:.1f} / "
                f"{theirs.position_error_max * 1e3:.0f}) | {mean_mm(feasible[0])} "
                f"({mean_mm(feasible[1])}) | {ours.floor_penetration * 1e3:.2f} "
                f"({theirs.floor_penetration * 1e3:.1f}) | {ours.skating_frames * 100:.1f} "
                f"({theirs.skating_frames * 100:.1f}) | {ours.self_penetration * 1e3:.2f} | "
                f"{ours.range_excess:.0e}, {ours.speed_excess or 0.0:.0e} | {fps:,.0f} "
                f"({mink_fps:,.0f}) | {first * 1e3:.0f} |"
            )
        frames = sum(row[1].frames for row in rows)
        contact = [row[2].skating_frames for row in rows]
        fair = [np.concatenate([row[8][side] for row in rows]) for side in (0, 1)]
        say()
        say(
            f"All clips ({frames} frames): mean keypoint error {weighted(rows, 2):.1f} mm "
            f"(mink {weighted(rows, 3):.1f} mm), on the {len(fair[0])} frames where neither "
            f"puts a geom more than {FLOOR_TOLERANCE * 1e3:.0f} mm below the floor "
            f"{mean_mm(fair[0])} mm (mink {mean_mm(fair[1])} mm); worst floor penetration "
            f"{max(r[2].floor_penetration for r in rows) * 1e3:.2f} mm (mink "
            f"{max(r[3].floor_penetration for r in rows) * 1e3:.1f} mm); skating frames up to "
            f"{max(contact) * 100:.1f} % a clip; arm into body "
            f"{max(r[2].self_penetration for r in rows) * 1e3:.2f} mm at most; range excess "
            f"{max(r[2].range_excess for r in rows):.0e}, speed excess "
            f"{max(r[2].speed_excess or 0.0 for r in rows):.0e}; frame loop "
            f"{frames / sum(r[1].frames / r[4] for r in rows):,.0f} frames/s (mink "
            f"{frames / sum(r[1].frames / r[6] for r in rows):,.0f})."
        )
        say()
        say(
            "The same mean keypoint error, each change alone: "
            + "; ".join(f"{label}: {error:.1f} mm" for label, error in errors.items())
            + "."
        )
        measured = [(row[0], gap) for row, gap in zip(rows, starts, strict=True) if gap is not None]
        say()
        if measured:
            say(
                "Starting at frame fps/2 instead of 0, the largest distance of a mapped body from "
                "the full run 1 s later: "
                + ", ".join(f"{name} {gap * 1e3:.1f} mm" for name, gap in measured)
                + "."
            )
        say()
        say(
            f"One step of the retargeting problem (15 pose tasks, ranges and speeds): "
            f"{without:.0f} µs without the FloorLimit, {with_floor:.0f} µs with it "
            f"({with_floor / without:.2f}x)."
        )


def mean_mm(errors: np.ndarray) -> str:
    """The mean of errors [m] in mm, or a dash for none."""
    return f"{errors.mean() * 1e3:.1f}" if errors.size else "-"


def weighted(rows, column: int) -> float:
    """The frame-weighted mean keypoint error [mm] of a metrics column."""
    frames = np.array([row[1].frames for row in rows])
    errors = np.array([row[column].position_error_mean for row in rows])
    return float((frames * errors).sum() / frames.sum() * 1e3)


if __name__ == "__main__":
    main()
