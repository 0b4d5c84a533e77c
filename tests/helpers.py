"""Helpers the tests share: random configurations, finite differences, the QP backends to test,
scenario runs."""

from __future__ import annotations

import _thread
import dataclasses
import functools
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest
import qpsolvers

import qpik
from qpik.experiments.scenario import Scenario, load_scenario

TASKS = Path(__file__).resolve().parents[1] / "tasks"
"""The scenario files (tests run from an empty working directory: see conftest.py)."""
ROBOTS = ("planar_2link", "panda", "ur5e")
HUMANOID_STEPS = 40
"""Steps of ``tasks/humanoid_feet_first.toml``'s run (37 DOF, three levels, speed limits that
saturate) on which the tests of its strict levels solve each level again with other backends."""
SOLVERS = ("daqp", "osqp", "clarabel", "proxqp", "quadprog")


def solver_params() -> list[object]:
    """Each backend qpik tests, skipped with a reason where it is not installed."""
    return [
        pytest.param(
            name,
            marks=pytest.mark.skipif(
                name not in qpsolvers.available_solvers,
                reason=f"QP backend {name} is not installed (pip install the 'dev' extra)",
            ),
        )
        for name in SOLVERS
    ]


def random_q(model: mujoco.MjModel, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
    """A configuration drawn uniformly inside the joint ranges, ``margin`` [rad] from each end."""
    q = model.qpos0.copy()
    for joint in range(model.njnt):
        low, high = model.jnt_range[joint]
        if model.jnt_limited[joint]:
            q[model.jnt_qposadr[joint]] = rng.uniform(low + margin, high - margin)
    return q


def finite_difference(task: qpik.Task, config: qpik.Configuration, v: np.ndarray) -> np.ndarray:
    """Central difference of ``-e`` along ``v``, stepping on the manifold with mj_integratePos."""
    model, q, eps = config.model, config.q, 1e-6
    errors = []
    for sign in (1.0, -1.0):
        moved = q.copy()
        mujoco.mj_integratePos(model, moved, v, sign * eps)
        config.update(moved)
        errors.append(task.error(config))
    config.update(q)
    return -(errors[0] - errors[1]) / (2 * eps)


def scenario_run(name: str, steps: int | None = None) -> tuple[Scenario, np.ndarray]:
    """A bundled scenario (``tasks/NAME.toml``) and the configurations of its run's first
    ``steps`` steps (all of them by default), ``(steps + 1, nq)``, the start first."""
    scenario = load_scenario(name)
    if steps is not None:
        scenario = dataclasses.replace(scenario, steps=steps)
    return scenario, scenario.run().trajectory


def arm_in_a_box() -> tuple[mujoco.MjModel, list[qpik.Limit], np.ndarray]:
    """A Panda with a box, its ranges and collision rows, and a configuration with the arm
    inside the box, where each collision pair asks to leave it and the ranges bar it: no step
    has a solution (an rng-0 restart of a solve once began there)."""
    panda_xml = (qpik.robots.ROBOTS_DIR / "panda.xml").read_text()
    box = '<geom name="box" type="box" size="0.1 0.1 0.1" pos="0.5 0 0.3"/>'
    model = mujoco.MjModel.from_xml_string(panda_xml.replace("<worldbody>", f"<worldbody>{box}", 1))
    limits = [
        qpik.JointPositionLimit(model),
        qpik.CollisionAvoidanceLimit(model, [(["link5", "link6", "link7", "hand"], ["box"])]),
    ]
    inside = np.array([1.764, -1.76, -1.556, -2.272, -0.374, 2.031, -2.897])
    return model, limits, inside


class _Interrupted(Exception):
    """Raised by :func:`seconds_to_interrupt`'s SIGINT handler."""


def seconds_to_interrupt(job: Callable[[], object], delay: float = 0.2) -> float:
    """Ctrl-C (SIGINT, as a terminal sends it) ``delay`` s into ``job``: the seconds from the
    start until the job gave way to it. Python runs the handler when control comes back to it, so
    a job that never looks for signals gives way only when it ends; give it one that would run
    for seconds. The handler raises an exception of its own, not KeyboardInterrupt, so that a late
    signal cannot stop pytest itself."""

    def handler(signum: int, frame: object) -> None:
        raise _Interrupted

    previous = signal.signal(signal.SIGINT, handler)
    timer = threading.Timer(delay, _thread.interrupt_main, (signal.SIGINT,))
    begun = time.perf_counter()
    try:
        timer.start()
        try:
            job()
        except _Interrupted:
            return time.perf_counter() - begun
        raise AssertionError(f"the job ended in {time.perf_counter() - begun:.2f} s, before Ctrl-C")
    finally:
        timer.cancel()
        timer.join()
        signal.signal(signal.SIGINT, previous)


def longest_pause(job: Callable[[int], object], size: int) -> tuple[float, float]:
    """Runs ``job(size)`` in a thread while this one reads the clock as fast as it can: the
    longest wait between two readings, and the job's wall time [s]. A job that held the GIL
    through a core call would pause this thread for that whole call. The size doubles until the
    job takes 0.3 s or more, on a fast machine too, so that the operating system's own pauses on
    a busy machine stay far below half of it."""
    for _ in range(8):
        pause, took = _pause_beside(functools.partial(job, size))
        if took >= 0.3:
            return pause, took
        size *= 2
    raise AssertionError(f"the job took {took:.3f} s at size {size // 2}: too short to tell")


def _pause_beside(job: Callable[[], object]) -> tuple[float, float]:
    """The longest wait between two clock readings of this thread while ``job`` runs in
    another, and the job's wall time [s]."""
    took: list[float] = []

    def run() -> None:
        begun = time.perf_counter()
        job()
        took.append(time.perf_counter() - begun)

    worker = threading.Thread(target=run)
    stamps = [time.perf_counter()]
    worker.start()
    while worker.is_alive():
        stamps.append(time.perf_counter())
    worker.join()
    assert took, "the job failed in its thread"
    return float(np.diff(stamps).max()), took[0]
