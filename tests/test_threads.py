"""Threads stepping and solving their own configurations: the same answers as one thread, and
the compiled core runs them in parallel (it releases the GIL)."""

from __future__ import annotations

import hashlib
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import mujoco
import numpy as np
import pytest
from helpers import longest_pause

import qpik
from qpik.solve import random_configuration

pytestmark = [
    pytest.mark.filterwarnings("ignore::qpik.OutsideJointRange"),
    pytest.mark.skipif(not qpik.compiled.AVAILABLE, reason="the compiled core is not built"),
]

THREADS = 4
DT = 0.01
STEPS = 6000  # of a long solve, about 0.04 s


@pytest.fixture
def switching() -> Iterator[None]:
    """Threads switched every 10 us, so that they interleave inside the Python glue."""
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)
    yield
    sys.setswitchinterval(interval)


def in_threads(jobs: list[Callable[[], Any]]) -> list[Any]:
    """Each job in its own thread, started together; their results in order (a job's exception
    is raised here)."""
    results: list[Any] = [None] * len(jobs)
    start = threading.Barrier(len(jobs))

    def run(index: int) -> None:
        start.wait()
        try:
            results[index] = jobs[index]()
        except BaseException as error:  # re-raised in the caller
            results[index] = error

    threads = [threading.Thread(target=run, args=(i,)) for i in range(len(jobs))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for result in results:
        if isinstance(result, BaseException):
            raise result
    return results


def starts(model: mujoco.MjModel, count: int) -> list[np.ndarray]:
    rng = np.random.default_rng(7)
    return [random_configuration(model, rng) for _ in range(count)]


def shared_problem(robot: str) -> tuple[mujoco.MjModel, list[qpik.Task], list[qpik.Limit]]:
    """One set of tasks and limits that every thread steps (a step only reads them)."""
    model = qpik.load_robot(robot)
    frame = "right_hand" if robot == "humanoid" else "ee"
    task = qpik.PoseTask(frame, "site", orientation_cost=0.5)
    home = qpik.Configuration(model).frame_pose(frame, "site")
    home[:3, 3] += [0.1, -0.05, 0.05]
    task.set_target(home)
    posture = qpik.PostureTask(model, cost=1e-2)
    limits: list[qpik.Limit] = [qpik.JointPositionLimit(model), qpik.JointVelocityLimit(model)]
    return model, [task, posture], limits


def stepped(model: mujoco.MjModel, tasks: list[Any], limits: list[Any], q: np.ndarray) -> Any:
    """60 steps by qpik.step (through the plan cache), then 60 by a Stepper: every dq."""
    config = qpik.Configuration(model, q)
    taken = []
    for _ in range(60):
        result = qpik.step(config, tasks, DT, limits)
        config.integrate(result.dq)
        taken.append(result.dq)
    stepper = qpik.Stepper(config, tasks, limits, dt=DT)
    taken += [stepper.step() for _ in range(60)]
    return np.array(taken), config.q


def solved(model: mujoco.MjModel, tasks: list[Any], limits: list[Any], q: np.ndarray) -> Any:
    """A solve with restarts (the core draws them through Python): its path and answer."""
    config = qpik.Configuration(model, q)
    found = qpik.solve(config, tasks[:1], limits, tol=1e-9, max_iters=300, restarts=5, seed=3)
    return found.trajectory, found.q, found.error_history


@pytest.mark.parametrize("robot", ["panda", "humanoid"])
@pytest.mark.parametrize("work", [stepped, solved])
@pytest.mark.usefixtures("switching")
def test_threads_give_the_answers_of_one_thread(robot: str, work: Callable[..., Any]) -> None:
    model, tasks, limits = shared_problem(robot)
    qs = starts(model, THREADS)
    if robot == "humanoid":
        for q in qs:
            q[3:7] = [1.0, 0.0, 0.0, 0.0]
    alone = [work(model, tasks, limits, q) for q in qs]
    together = in_threads([lambda q=q: work(model, tasks, limits, q) for q in qs])
    for ours, theirs in zip(together, alone, strict=True):
        for a, b in zip(ours, theirs, strict=True):
            np.testing.assert_array_equal(a, b)  # bit for bit


def unreachable(model: mujoco.MjModel) -> tuple[qpik.Configuration, qpik.PoseTask, list[Any]]:
    """The Panda's end effector sent 3 m away: a solve of it runs all its max_iters."""
    config = qpik.Configuration(model)
    task = qpik.PoseTask("ee", "site")
    far = config.frame_pose("ee", "site")
    far[:3, 3] += [3.0, 0.0, 0.0]
    task.set_target(far)
    limits = [qpik.JointPositionLimit(model)]
    return config, task, limits


def long_solve(model: mujoco.MjModel, steps: int = STEPS) -> Callable[[], float]:
    """A solve of a fixed number of steps in the core (an unreachable target, no restarts, so
    no call back into Python): a job that only the GIL could keep from running beside another;
    returns its wall time [s]."""
    config, task, limits = unreachable(model)

    def run() -> float:
        begun = time.perf_counter()
        found = qpik.solve(config, [task], limits, tol=1e-12, max_iters=steps)
        assert found.iterations == steps
        return time.perf_counter() - begun

    return run


def test_python_runs_while_the_core_solves(panda: mujoco.MjModel) -> None:
    # A thread holding the GIL through its solve would stop this one for the whole solve.
    pause, took = longest_pause(lambda steps: long_solve(panda, steps)(), 5 * STEPS)
    assert pause < 0.5 * took, f"the longest pause {pause:.3f} s of a {took:.3f} s solve"


def concurrency(jobs: list[Callable[[], object]]) -> float:
    """The jobs run each in its own thread: the process's CPU time over the wall time, how many
    of them ran at once on average. Work that holds the GIL gives 1.00 whatever the cores (two
    pure-Python loops: 0.996-1.005); it does not depend on how fast each job ran, so neither a
    busy machine's slow spells nor two jobs contending for caches or memory move it."""
    wall, cpu = time.perf_counter(), time.process_time()
    in_threads(jobs)
    return (time.process_time() - cpu) / (time.perf_counter() - wall)


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="two threads at once need 2 cores")
def test_two_threads_solve_two_problems_at_once(panda: mujoco.MjModel) -> None:
    # Held through the core, the GIL would let one solve run at a time: a concurrency of 1.00.
    # Released, the two run side by side where a second core is free (1.5-1.98 here, over 0.06 s
    # solves). Where it is not, the solves show about 1 too; then the same measure of work that
    # surely runs without the GIL (hashing 64 MiB) shows whether a core was free. Measured up to
    # 5 times, the solves must once run at once; a held GIL would fail whenever a core is free.
    solves = [long_solve(panda, 2 * STEPS), long_solve(panda, 2 * STEPS)]  # own configurations
    for solve in solves:
        solve()  # the plans built
    data = bytes(64 << 20)
    measured = []
    for _ in range(5):
        solving = concurrency(solves)
        if solving > 1.3:
            return
        hashing = concurrency([lambda: hashlib.sha256(data).digest()] * 2)
        if hashing > 1.5:  # a second core was free, and the solves did not use it
            measured.append((solving, hashing))
    if not measured:
        pytest.skip("no second core free now: work without the GIL ran at most 1.5 at once")
    shown = ", ".join(f"{solving:.2f} ({hashing:.2f})" for solving, hashing in measured)
    pytest.fail(f"threads running at once, solves (hashing): {shown}")


def refusal(move: Callable[[], object]) -> str | None:
    """ConcurrentUse's message where ``move()`` is refused (another thread's call on its
    configuration runs), else None: it ran."""
    try:
        move()
    except qpik.ConcurrentUse as error:
        return str(error)
    return None


def test_one_configuration_stepped_from_two_threads_at_once_raises(
    panda: mujoco.MjModel,
) -> None:
    # The core works on the configuration's mjData with the GIL released: a second thread
    # stepping it meanwhile would race (it gave NaN); it is refused instead, and the call
    # running is untouched.
    config, task, limits = unreachable(panda)
    qpik.solve(config, [task], limits, tol=1e-12, max_iters=2)  # the solve's plan built
    found: list[Any] = []
    began = threading.Event()

    def solve() -> None:
        began.set()
        found.append(qpik.solve(config, [task], limits, tol=1e-12, max_iters=5 * STEPS))

    worker = threading.Thread(target=solve)
    stepper = qpik.Stepper(config, [task], limits, dt=DT)
    still, home = np.zeros(panda.nv), panda.qpos0.copy()
    moves: dict[str, Callable[[], object]] = {
        "step": lambda: qpik.step(config, [task], DT, limits),
        "Stepper": stepper.step,
        "step in Python": lambda: qpik.step(config, [task], DT, limits, method="pinv"),
        "integrate": lambda: config.integrate(still),
        "integrate in Python": lambda: config.integrate([0.0] * panda.nv),
        "update": lambda: config.update(home),
    }
    refused: dict[str, str] = {}

    def attempt(names: Iterable[str]) -> None:
        for name in names:
            message = refusal(moves[name])
            if message is not None:
                refused[name] = message

    worker.start()
    began.wait()
    # Into the core first: the compiled integrate holds the GIL from its claim to its release,
    # so it cannot refuse the solve; its first refusal says the solve is in the core (a move
    # that lets the GIL go while it holds the configuration could take it before the solve).
    while worker.is_alive() and not refused:
        attempt(["integrate"])
    while worker.is_alive() and len(refused) < len(moves):
        attempt(moves)
    worker.join()
    assert found, "the solve was refused or failed in its thread"
    assert set(refused) == set(moves), "a move beside the running solve was taken"
    assert all("two threads at once" in message for message in refused.values())
    assert found[0].iterations == 5 * STEPS and np.all(np.isfinite(found[0].q))
    assert np.all(np.isfinite(qpik.step(config, [task], DT, limits).dq))  # free again


def test_a_configuration_read_in_python_refuses_the_cores_calls_from_another_thread(
    panda: mujoco.MjModel,
) -> None:
    # The Python path holds the configuration while it reads or moves its mjData (as a step
    # in Python does): a compiled call on it from another thread meanwhile is refused, and runs
    # once the Python path is done. The thread that holds it may enter again (a retry that the
    # core calls back steps and integrates in Python on the thread of the call).
    config, task, limits = unreachable(panda)
    qpik.step(config, [task], DT, limits)  # the step's plan built

    def step() -> str | None:
        return refusal(lambda: qpik.step(config, [task], DT, limits))

    with config._claimed():
        assert "two threads at once" in (in_threads([step])[0] or "stepped")
        config.integrate(np.zeros(panda.nv))  # this thread's own call enters again
    assert in_threads([step]) == [None]
