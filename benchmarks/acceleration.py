"""LowAccelerationTask and AccelerationLimit: their effect, their soak, and their cost per step.

The noisy-target run and the soak are :func:`smoothing.noisy_hand` and
:func:`smoothing.acceleration_soak` (tests/smoothing.py), which the tests run short. The step
times are the compiled step of a reach (pose, posture, position and velocity limits) of the Panda
and of the humanoid's right hand, without and with each new item at the same configuration.

    python benchmarks/acceleration.py          # 2,000 noisy steps, 10,000 soak steps, 15 repeats
    python benchmarks/acceleration.py --quick  # 300 noisy steps, 1,000 soak steps, 3 repeats
"""

from __future__ import annotations

import argparse
import copy
from collections.abc import Callable

from _common import add_out_option, machine, median, per_call_us, progress, written
from smoothing import DT, acceleration_soak, noisy_hand

import qpik


def step_times_us(robot: str, steps: int, repeats: int) -> tuple[float, float, float]:
    """The compiled step's median time [µs] of the robot's reach without, with a
    LowAccelerationTask, and with an AccelerationLimit, each at the same configuration (ten steps
    into the reach, so both items are active), the three timed in turn in each repeat."""
    model = qpik.load_robot(robot)
    site = "ee" if robot != "humanoid" else "right_hand"
    config = qpik.Configuration(model)
    reacher = qpik.PoseTask(site, "site", gain=0.2)
    target = config.frame_pose(site, "site")
    target[:3, 3] += 0.1
    reacher.set_target(target)
    posture = qpik.PostureTask(model, cost=1e-2)
    posture.set_target(config.q)
    tasks: list[qpik.Task] = [reacher, posture]
    limits: list[qpik.Limit] = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    for _ in range(10):
        config.integrate(qpik.step(config, tasks, DT, limits=limits).dq)
    variants = [
        (tasks, limits),
        ([*tasks, qpik.LowAccelerationTask(model, cost=0.5)], limits),
        (tasks, [*limits, qpik.AccelerationLimit(model, 20.0)]),
    ]
    copies = [copy.copy(config) for _ in variants]  # a plan each, the same state

    def timer(index: int) -> Callable[[int], None]:
        variant_tasks, variant_limits = variants[index]
        state = copies[index]

        def run(count: int) -> None:
            for _ in range(count):
                qpik.step(state, variant_tasks, DT, limits=variant_limits)

        return run

    runs = [timer(i) for i in range(len(variants))]
    for (variant_tasks, variant_limits), state in zip(variants, copies, strict=True):
        result = qpik.step(state, variant_tasks, DT, limits=variant_limits)
        assert isinstance(result.computed, qpik.compiled.CompiledStep)
    times: list[list[float]] = [[] for _ in variants]
    for _ in range(repeats):
        for index, run in enumerate(runs):
            times[index].append(per_call_us(run, steps))
    base, task, limit = (median(t) for t in times)
    return base, task, limit


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short run")
    add_out_option(parser)
    args = parser.parse_args()
    noisy, soaked, repeats = (300, 1_000, 3) if args.quick else (2_000, 10_000, 15)
    with written(__file__, args.out, full=not args.quick) as say:
        say(f"dt {DT} s, daqp, compiled path; {machine()}")
        say()
        rough, smooth = noisy_hand(noisy, None), noisy_hand(noisy, cost=0.5)
        say(
            f"Humanoid right hand, {noisy} steps after targets with 5 mm Gaussian noise (gain 0.2):"
        )
        say()
        say(
            "| | p95 joint acceleration [rad/s²] | mean error to target [mm] "
            "| to clean target [mm] |"
        )
        say("|---|---:|---:|---:|")
        for name, r in (("without", rough), ("LowAccelerationTask(cost=0.5)", smooth)):
            say(
                f"| {name} | {r.acceleration_p95:.2f} | {1e3 * r.error:.2f} "
                f"| {1e3 * r.clean_error:.2f} |"
            )
        cut = 1 - smooth.acceleration_p95 / rough.acceleration_p95
        say(
            f"| change | {-100 * cut:+.1f} % | {100 * (smooth.error / rough.error - 1):+.1f} % "
            f"| {100 * (smooth.clean_error / rough.clean_error - 1):+.1f} % |"
        )
        say()
        say(
            f"Soak: {soaked} steps toward a random target drawn every 100 steps, position, "
            "velocity and AccelerationLimit(model, 20.0):"
        )
        say()
        say(
            "| robot | steps | refused | excess where not relaxed [rad] | relaxed steps "
            "| relaxed DOFs | relaxed DOF off its point [rad] | range/speed violation [rad] |"
        )
        say("|---|---:|---:|---:|---:|---:|---:|---:|")
        for robot in ("panda", "humanoid"):
            s = acceleration_soak(
                robot, soaked, progress=lambda done, r=robot: progress(r, done, soaked)
            )
            say(
                f"| {robot} | {s.steps} | {s.refusals} | {s.excess:.1e} | {s.relaxed_steps} "
                f"| {s.relaxed_dofs} | {s.pinned:.1e} | {s.other_violation:.1e} |"
            )
        say()
        steps = 200 if args.quick else 1000
        say(f"Compiled step [µs], median of {repeats} runs of {steps} steps:")
        say()
        say(
            "| robot | without | with LowAccelerationTask | ratio | with AccelerationLimit "
            "| ratio |"
        )
        say("|---|---:|---:|---:|---:|---:|")
        for robot in ("panda", "humanoid"):
            base, task, limit = step_times_us(robot, steps, repeats)
            say(
                f"| {robot} | {base:.1f} | {task:.1f} | {task / base:.2f} | {limit:.1f} "
                f"| {limit / base:.2f} |"
            )


if __name__ == "__main__":
    main()
