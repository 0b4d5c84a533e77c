"""Strict task priorities on each QP backend: the floating-base and the arm scenario.

For each scenario with priority levels and each installed backend:

* its run: the scenario run with that backend (``qpik compare``'s "strict" row), measured by the
  top level's largest position error at the end and over the run [m] (``top end``, ``top max``),
  or the step at which it stopped and what its first try gave (the retry failed too);
* daqp's steps: every step of daqp's run of the scenario solved again by the backend, from the
  same configuration: how many it refused (``NoSolutionFound``), the largest difference of the
  others from daqp's step [rad or m], and the mean time of a step.

A backend's options for the levels are its ``BACKEND.level_options`` (:mod:`qpik.qp.backends`);
``--set`` changes them for the ``--solver`` given, to measure what an option does.

    python benchmarks/strict_backends.py [--quick]                        # every backend
    python benchmarks/strict_backends.py --solver proxqp --set mu_in=1e-3  # one option changed
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import qpsolvers
from _common import add_out_option, machine, written

import qpik
from qpik.experiments.scenario import Scenario, load_scenario
from qpik.solve import Progress

LIBC = ctypes.CDLL(None)
TASKS = Path(__file__).resolve().parents[1] / "tasks"
SCENARIOS = ("quad_panda_feet_first.toml", "panda_hand_over_elbow.toml")
SOLVERS = [
    s
    for s in ("daqp", "quadprog", "clarabel", "proxqp", "osqp")
    if s in qpsolvers.available_solvers
]


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Standard output closed at the descriptor: osqp's C code prints "Polishing not needed"."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
    try:
        yield
    finally:
        sys.stdout.flush()  # what was buffered, in Python and in C, goes to /dev/null too
        LIBC.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)


def own_run(scenario: Scenario) -> str:
    """The scenario run with its backend: the top level's errors, or where and why it stopped."""
    steps = [0]

    def count(label: str) -> Progress:
        return lambda iterations, errors: steps.__setitem__(0, iterations)

    try:
        row = qpik.compare(scenario, ["strict"], progress=count).rows[0]
    except qpik.NoSolutionFound as error:
        first_try = error.status.split("; retried")[0]
        return f"stops at step {steps[0] + 1} ({first_try}) | -"
    return f"{row.measures['top end [m]']:.3g} | {row.measures['top max [m]']:.3g}"


def daqps_steps(scenario: Scenario, trajectory: np.ndarray) -> str:
    """daqp's steps solved again by the scenario's backend: refusals, largest difference, time."""
    config = scenario.configuration()
    refused, worst, seconds = 0, 0.0, 0.0
    for q in trajectory[:-1]:
        config.update(q)
        arguments = (config, scenario.tasks, scenario.dt, scenario.limits)
        reference = qpik.step(*arguments, damping=scenario.damping, solver="daqp").dq
        start = time.perf_counter()
        try:
            dq = qpik.step(*arguments, damping=scenario.damping, solver=scenario.solver).dq
        except qpik.NoSolutionFound:
            refused += 1
            continue
        finally:
            seconds += time.perf_counter() - start
        worst = max(worst, float(np.abs(dq - reference).max()))
    steps = len(trajectory) - 1
    return f"{refused} of {steps} | {worst:.2g} | {seconds / steps * 1e3:.2g}"


def parse_settings(pairs: list[str]) -> dict[str, object]:
    """``KEY=VALUE`` pairs as settings, each value an int, a float or else a string."""
    settings: dict[str, object] = {}
    for pair in pairs:
        key, _, text = pair.partition("=")
        value: object = text
        for kind in (int, float):
            try:
                value = kind(text)
                break
            except ValueError:
                continue
        settings[key] = value
    return settings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the first 30 steps of each run")
    parser.add_argument("--solver", choices=SOLVERS, help="only this backend")
    parser.add_argument("--scenario", choices=SCENARIOS, help="only this scenario")
    parser.add_argument(
        "--set", nargs="*", default=[], metavar="KEY=VALUE", help="level_options of --solver"
    )
    add_out_option(parser)
    args = parser.parse_args()
    solvers = [args.solver] if args.solver else SOLVERS
    if args.set:
        if not args.solver:
            parser.error("--set needs --solver")
        qpik.qp.backends.backend(args.solver).level_options.update(parse_settings(args.set))
    with written(
        __file__, args.out, full=not (args.quick or args.solver or args.scenario or args.set)
    ) as say:
        levels = {s: qpik.qp.backends.backend(s).level_options for s in solvers}
        say(f"{machine()}; level options: {levels}")
        say()
        say(
            "| scenario | backend | run: top end [m] | top max [m] "
            "| daqp's steps: refused | largest difference | step [ms] |"
        )
        say("|---|---|---|---|---|---|---|")
        for name in [args.scenario] if args.scenario else SCENARIOS:
            scenario = load_scenario(TASKS / name)
            if args.quick:
                scenario = replace(scenario, steps=min(scenario.steps, 30))
            daqp = replace(scenario, solver="daqp")
            trajectory = qpik.compare(daqp, ["strict"]).runs[0].trajectory
            for solver in solvers:
                on = replace(scenario, solver=solver)
                with quiet():
                    cells = f"{own_run(on)} | {daqps_steps(on, trajectory)}"
                say(f"| {name} | {solver} | {cells} |", flush=True)


if __name__ == "__main__":
    main()
