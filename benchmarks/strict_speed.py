"""Strict priorities, compiled core against the Python reference: time per step + integrate.

Each scenario with priority levels is run from its start, step after step, by ``qpik.step``
(which takes the compiled core) and by the Python reference path
(:func:`qpik.step.step_with`, what ``qpik.step`` runs for a subclassed task or another backend),
and with every task at one level (weighted, compiled) for scale. mink and PlaCo have no strict
hierarchy of tasks, so there is no peer to put beside these. The three loops alternate over
several repeats, and the table reports medians and the ratio.

    python benchmarks/strict_speed.py [--quick]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from _common import add_out_option, machine, median, per_call_us, written

import qpik
from qpik.experiments.bundled import find_scenario
from qpik.experiments.scenario import Scenario, load_scenario
from qpik.step import step_options, step_with

SCENARIOS = ("panda_hand_over_elbow", "quad_panda_feet_first", "humanoid_feet_first")


def loop(scenario: Scenario, path: str) -> Callable[[int], None]:
    """``calls`` steps of the scenario from its start: "compiled", "python" or "weighted"."""
    tasks, limits = list(scenario.tasks), list(scenario.limits)
    if path == "weighted":
        tasks = [task.at_priority(0) for task in tasks]
    options = step_options(scenario.dt, scenario.damping, "qp", "daqp", None)
    config = scenario.configuration()
    start = config.q

    def run(calls: int) -> None:
        config.update(start)
        for _ in range(calls):
            if path == "python":
                dq = step_with(config, tasks, limits, options).dq
            else:
                dq = qpik.step(config, tasks, scenario.dt, limits, damping=scenario.damping).dq
            config.integrate(dq)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats of 30 steps")
    add_out_option(parser)
    args = parser.parse_args()
    repeats, calls = (3, 30) if args.quick else (9, 150)
    with written(__file__, args.out, full=not args.quick) as say:
        say(f"step + integrate, median of {repeats} repeats of {calls} steps; {machine()}")
        core = "compiled core" if qpik.compiled.AVAILABLE else f"Python ({qpik.compiled.REASON})"
        say(f"qpik {qpik.__version__}; qpik.step runs on: {core}")
        say()
        header = "| scenario | DOF | levels | compiled [us] | Python [us] | compiled/Python |"
        say(f"{header} weighted [us] |")
        say("|---|---:|---:|---:|---:|---:|---:|")
        for name in SCENARIOS:
            scenario = load_scenario(find_scenario(name))
            loops = [loop(scenario, path) for path in ("compiled", "python", "weighted")]
            for run in loops:
                run(5)
            times: list[list[float]] = [[] for _ in loops]
            for _ in range(repeats):
                for run, samples in zip(loops, times, strict=True):
                    samples.append(per_call_us(run, calls))
            ours, python, weighted = (median(samples) for samples in times)
            levels = len({task.priority for task in scenario.tasks})
            cells = [str(scenario.model.nv), str(levels), f"{ours:.0f}", f"{python:.0f}"]
            cells += [f"{ours / python:.3f}", f"{weighted:.0f}"]
            say(f"| {name} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
