"""
qpik's compiled core: the step's kernels, its QP (DAQP) and the solve loop.
"""

from collections.abc import Callable, Sequence
from typing import Annotated

import numpy
from numpy.typing import NDArray


TASK_KERNELS: list = ...

LIMIT_KERNELS: list = ...

MUJOCO_HEADER_VERSION: int = 4001000

def mujoco_library_version() -> int:
    """mj_version() of the libmujoco this extension loaded."""

NON_FINITE: int = -1000

LARGEST: float = 1e+100

ORTHONORMAL_TOLERANCE: float = 1e-06

PRIMAL_TOLERANCE: float = 1e-12

LEVEL_PROX_STATIONARITY: float = 1e-14

WELL_SCALED: tuple = (1e-06, 1000000.0)

COLUMN_SCALES: tuple = (1e-08, 1000.0)

MARGIN: float = 1e-09

RANK_TOLERANCE: float = 1e-10

FEASIBILITY_TOLERANCE: float = 1e-09

UNCONSTRAINED_PIVOT: float = 2e-11

UNCONSTRAINED_SPREAD: float = 2251799813685.248

STALL_ITERS: int = 20

STALL_FACTOR: float = 2.0

BOUND_TOLERANCE: float = 1e-09

def pose_target(value: object | None) -> object:
    """
    A read-only copy of value where it is a float64 C-ordered 4x4 numpy array that passes se3.transform's checks; None otherwise.
    """

def integrate(model: int, data: int, dq: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], previous: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu')]) -> bool:
    """
    q ← q ⊕ dq and kinematics, and previous ← dq, as Configuration.integrate; False (nothing done) for a dq or previous of the wrong size, or a dq non-finite or beyond 1e100; ConcurrentUse where another thread's call on the configuration runs.
    """

class Claim:
    """
    A context in which this thread reads or moves a configuration (its mjData's address) in Python: ConcurrentUse on entering where another thread's call on it runs, and for another thread's call on it until the context ends.
    """

    def __init__(self, data: int) -> None: ...

    def __enter__(self) -> None: ...

    def __exit__(self, type: object | None, value: object | None, traceback: object | None) -> None: ...

class Layout:
    """Where the parts of a step lie in its record (src/core.h)."""

    @property
    def nv(self) -> int: ...

    @property
    def errors(self) -> int: ...

    @property
    def rows(self) -> int: ...

    @property
    def equalities(self) -> int: ...

    @property
    def inequalities(self) -> int: ...

    @property
    def bounded(self) -> int: ...

    @property
    def dq(self) -> int: ...

    @property
    def error(self) -> int: ...

    @property
    def damping(self) -> int: ...

    @property
    def exitflag(self) -> int: ...

    @property
    def lower(self) -> int: ...

    @property
    def upper(self) -> int: ...

    @property
    def jacobian(self) -> int: ...

    @property
    def target(self) -> int: ...

    @property
    def eq_matrix(self) -> int: ...

    @property
    def eq_vector(self) -> int: ...

    @property
    def in_matrix(self) -> int: ...

    @property
    def in_vector(self) -> int: ...

    @property
    def multipliers(self) -> int: ...

    @property
    def own_bounds(self) -> int: ...

    @property
    def in_count(self) -> int: ...

    @property
    def in_labels(self) -> int: ...

    @property
    def size(self) -> int: ...

class Plan:
    def __init__(self, model: int, data: int, previous: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu')]) -> None: ...

    def add_task(self, name: str, parameters: dict) -> None:
        """
        Adds the task kernel `name`, made from its class's kernel_parameters(model).
        """

    def add_limit(self, name: str, parameters: dict) -> None:
        """
        Adds the limit kernel `name`, made from its class's kernel_parameters(model).
        """

    def limit_dofs(self, index: int) -> list[int]:
        """The DOFs a limit bounds, in the order of its bounds in the record."""

    def limit_labels(self, index: int) -> tuple[int, int]:
        """How many labels a limit's equality and inequality rows draw from."""

    def set_levels(self, levels: Annotated[NDArray[numpy.int32], dict(shape=(None,), order='C', device='cpu', writable=False)]) -> None: ...

    def task_rows(self) -> list[int]: ...

    def finish(self) -> Layout: ...

    def set_target(self, index: int, values: object) -> None:
        """Copies a task's target (its class's kernel_target()) into its kernel."""

    def tune(self, index: int, cost: list, gain: float, lm_damping: float) -> bool:
        """
        A task's new cost, gain and lm_damping (its class's kernel_tuning()); False where its rows of nonzero cost would change, and then the plan must be rebuilt.
        """

    def step(self, dt: float, damping: float, adaptive: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)] | None) -> NDArray[numpy.float64]: ...

    def solve(self, position_tol: float, orientation_tol: float, restart_qpos: Annotated[NDArray[numpy.int32], dict(shape=(None,), order='C', device='cpu', writable=False)], restart_low: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], restart_high: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], restarts: int, dt: float, damping: float, adaptive: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)] | None, max_iters: int, deadline: float, seed: object | None, retry: Callable) -> dict:
        """
        qpik.solve's loop, its restarts drawn from np.random.default_rng(seed).
        """

    def daqp_heap_allocations(self) -> int:
        """
        Allocations DAQP took from the heap because the arena was too small (then grown).
        """

    def step_integrate(self, dt: float, damping: float, adaptive: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)] | None, record: object, integrate: bool) -> bool:
        """
        One step into record (layout.size values) and, where DAQP solved it and integrate is set, q <- q + dq as Configuration.integrate; False (nothing integrated) where DAQP did not solve it or its dq is not finite.
        """

    def track(self, targets: Sequence[tuple[int, Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)]]], frames: int, steps_per_frame: int, dt: float, damping: float, adaptive: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)] | None, retry: Callable) -> dict:
        """
        qpik.track's frames, the GIL released: q, dq (of each frame's last step) and the tasks' error norms after each frame, and which limits bound in it.
        """

def solve_many(plans: Sequence[Plan], retries: Sequence[Callable], targets: Sequence[tuple[int, Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)]]], starts: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], position_tol: float, orientation_tol: float, restart_qpos: Annotated[NDArray[numpy.int32], dict(shape=(None,), order='C', device='cpu', writable=False)], restart_low: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], restart_high: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], restarts: int, dt: float, damping: float, adaptive: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)] | None, max_iters: int, max_time: float, seeds: Sequence[object]) -> dict:
    """
    N solves of Plan.solve, one thread per plan, the GIL released: solve i with each (task, targets) pair's row i as that task's target, from starts[i], drawing from np.random.default_rng(seeds[i]) (an int or None); a dict of q (N x nq), errors (N x 2), time, iterations and converged (N each).
    """

def uniforms(seed: object | None, count: int) -> NDArray[numpy.float64]:
    """
    The first count uniforms a solve's restarts draw for seed (an int, None or a np.random.SeedSequence): np.random.default_rng(seed).random(count).
    """
