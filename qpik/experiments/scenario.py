"""Scenario files: a constrained IK run described as data (TOML), and the summary of a run."""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .._util.validate import count, positive
from ..configuration import Configuration, quiet_configuration
from ..exceptions import QpikError, ScenarioError
from ..limits.limit import SCENARIO_LIMITS, Limit
from ..mobile.baselines import check_polar_gains
from ..qp.backends import check_solver
from ..qp.damping import AdaptiveDamping
from ..qp.methods import METHODS
from ..robots import load_robot
from ..solve import Progress, SolveResult, solve
from ..step import Method
from ..tasks.task import SCENARIO_TASKS, Task
from .bundled import find_scenario

TOP_KEYS: dict[str, Any] = {
    "description": str,
    "robot": str,
    "start": list,
    "keyframe": str,
    "dt": float,
    "steps": int,
    "damping": float,
    "method": str,
    "solver": str,
    "gamma": float,
    "tol": float,
    "tasks": list,
    "limits": list,
    "polar": dict,
}
DEFAULTS: dict[str, Any] = {
    "description": "",
    "dt": 0.01,
    "steps": 1000,
    "damping": 1e-2,
    "method": "qp",
    "solver": "daqp",
    "gamma": None,
    "tol": 1e-4,
    "limits": [],
}


@dataclass
class Scenario:
    """A run read from a scenario file; ``docs/scenario-files.md`` gives the format."""

    path: Path
    description: str
    robot: str
    model: mujoco.MjModel
    start: np.ndarray
    tasks: list[Task]
    limits: list[Limit]
    dt: float
    steps: int
    damping: float
    method: Method
    solver: str
    gamma: float | None
    tol: float
    polar: tuple[float, float, float] | None = None

    @property
    def robot_source(self) -> str | Path:
        """What :func:`qpik.load_robot` loaded: the bundled name, or the robot file's path
        taken from the scenario's folder."""
        return _robot_path(self.path, self.robot)

    def configuration(self) -> Configuration:
        """A configuration at the start, without a second warning if it is outside the joint
        ranges: loading the file warned already."""
        return quiet_configuration(self.model, self.start)

    def run(
        self,
        method: Method | None = None,
        damping: float | AdaptiveDamping | None = None,
        limits: Sequence[Limit] | None = None,
        tasks: Sequence[Task] | None = None,
        progress: Progress | None = None,
    ) -> SolveResult:
        """Run from the start until converged (one descent, no trust region but the scenario's
        limits), with the scenario's method, damping, limits and tasks, or these;
        ``progress`` as for :func:`qpik.solve`."""
        return solve(
            self.configuration(),
            self.tasks if tasks is None else tasks,
            self.limits if limits is None else limits,
            dt=self.dt,
            damping=self.damping if damping is None else damping,
            method=self.method if method is None else method,
            solver=self.solver,
            tol=self.tol,
            max_iters=self.steps,
            max_step=None,
            gamma=self.gamma,
            progress=progress,
        )


MAX_SCENARIO_BYTES = 1 << 20
"""Largest scenario file read [bytes]: a larger file is not a scenario."""


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file, or a bundled scenario by name ("panda_reach").

    A robot given as a relative path (``robot = "arm.xml"``) is found next to the file, not in
    the current folder. A start outside the joint ranges warns (:class:`OutsideJointRange`).

    Raises:
        ScenarioError: naming the file and the bad key or value, and what would be valid.
    """
    path = find_scenario(path)
    if path.exists() and not path.is_file():  # a FIFO would block the read, a device not end
        raise ScenarioError(
            f"{path}: not a regular file (a folder, pipe or device); give a scenario file (TOML)"
        )
    try:
        with path.open("rb") as file:
            raw = file.read(MAX_SCENARIO_BYTES + 1)
        if len(raw) > MAX_SCENARIO_BYTES:
            raise ScenarioError(
                f"{path}: larger than {MAX_SCENARIO_BYTES} bytes; a scenario file is a short TOML "
                "text"
            )
        data = tomllib.loads(raw.decode("utf-8"))
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read the file ({error.strerror})") from error
    except UnicodeDecodeError as error:
        raise ScenarioError(
            f"{path}: not UTF-8 text ({error.reason} at byte {error.start})"
        ) from error
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from error
    except RecursionError as error:
        raise ScenarioError(
            f"{path}: nested too deeply to read; a scenario's tables and arrays nest a few levels"
        ) from error
    try:
        return _build(path, data)
    except ScenarioError:
        raise
    except QpikError as error:
        raise ScenarioError(f"{path}: {error}") from error


def _build(path: Path, data: dict[str, Any]) -> Scenario:
    _check_keys(path, "", data, TOP_KEYS)
    for key in ("robot", "tasks"):
        if key not in data:
            raise ScenarioError(f"{path}: missing required key {key!r}")
    values = DEFAULTS | data
    positive(values["dt"], "dt")
    positive(values["damping"], "damping", allow_zero=True)
    positive(values["tol"], "tol")
    if values["gamma"] is not None:
        positive(values["gamma"], "gamma")
    count(values["steps"], "steps")
    if values["method"] not in METHODS:
        raise ScenarioError(
            f"{path}: method must be one of {tuple(METHODS)}, got {values['method']!r}"
        )
    check_solver(values["solver"])
    model = load_robot(_robot_path(path, values["robot"]))
    with _located(path, "start"):
        config = Configuration(model, values.get("start"), values.get("keyframe"))
    start = config.q
    tasks, limits = [], []
    for i, entry in enumerate(values["tasks"]):
        with _located(path, f"tasks[{i}]"):
            tasks.append(_task(path, f"tasks[{i}]", entry, model, config))
    if all(task.goal_error(config) is None for task in tasks):
        raise ScenarioError(
            f"{path}: tasks must include one with a goal (such as a pose task), whose error "
            "judges convergence"
        )
    for i, entry in enumerate(values["limits"]):
        with _located(path, f"limits[{i}]"):
            limits.append(_limit(path, f"limits[{i}]", entry, model))
    return Scenario(
        path=path,
        description=values["description"],
        robot=values["robot"],
        model=model,
        start=start,
        tasks=tasks,
        limits=limits,
        dt=values["dt"],
        steps=values["steps"],
        damping=values["damping"],
        method=values["method"],
        solver=values["solver"],
        gamma=values["gamma"],
        tol=values["tol"],
        polar=_polar_gains(path, values.get("polar")),
    )


def _robot_path(path: Path, robot: str) -> str | Path:
    """A bundled robot's name as it is; a relative file path taken from the scenario's folder."""
    given = Path(robot)
    if (given.suffix == "" and given.parent == Path(".")) or given.is_absolute():
        return robot
    return path.parent / given


@contextmanager
def _located(path: Path, where: str) -> Iterator[None]:
    """Tell a QpikError raised inside where in the file it comes from."""
    try:
        yield
    except ScenarioError:
        raise
    except QpikError as error:
        separator = " " if str(error).startswith("(") else ": "
        raise ScenarioError(f"{path}: {where}{separator}{error}") from error


def _task(path: Path, where: str, entry: Any, model: mujoco.MjModel, config: Configuration) -> Task:
    cls = SCENARIO_TASKS[_entry_type(path, where, entry, SCENARIO_TASKS)]
    return cls.from_scenario(_options(path, where, entry, cls.scenario_keys), model, config)


def _limit(path: Path, where: str, entry: Any, model: mujoco.MjModel) -> Limit:
    cls = SCENARIO_LIMITS[_entry_type(path, where, entry, SCENARIO_LIMITS)]
    return cls.from_scenario(_options(path, where, entry, cls.scenario_keys), model)


def _options(path: Path, where: str, entry: dict[str, Any], keys: Any) -> dict[str, Any]:
    """The table's keys but ``type``, after checking them against the class's schema."""
    _check_keys(path, where, entry, {"type": str, **keys})
    return {key: value for key, value in entry.items() if key != "type"}


def _entry_type(path: Path, where: str, entry: Any, kinds: dict[str, Any]) -> str:
    if not isinstance(entry, dict):
        raise ScenarioError(f"{path}: {where} must be a table, got {entry!r}")
    kind = entry.get("type")
    if kind not in kinds:
        raise ScenarioError(
            f"{path}: {where}.type must be one of {sorted(kinds)}, got {kind!r}{_hint(kind, kinds)}"
        )
    return str(kind)


def _check_keys(path: Path, where: str, table: dict[str, Any], schema: dict[str, Any]) -> None:
    prefix = f"{where}." if where else ""
    for key, value in table.items():
        if key not in schema:
            raise ScenarioError(
                f"{path}: unknown key {prefix}{key!r}{_hint(key, schema)}; "
                f"valid keys: {sorted(schema)}"
            )
        expected = schema[key] if isinstance(schema[key], tuple) else (schema[key],)
        accepted = expected + ((int,) if float in expected else ())
        if (isinstance(value, bool) and bool not in expected) or not isinstance(value, accepted):
            names = " or ".join(t.__name__ for t in expected)
            article = "an" if names[0] in "aeiou" else "a"
            raise ScenarioError(f"{path}: {prefix}{key} must be {article} {names}, got {value!r}")


def _hint(word: Any, choices: dict[str, Any]) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _polar_gains(path: Path, table: dict[str, Any] | None) -> tuple[float, float, float] | None:
    """The ``[polar]`` table's gains [1/s] for the polar-controller baseline row of compare."""
    if table is None:
        return None
    schema = {"k_rho": float, "k_alpha": float, "k_beta": float}
    _check_keys(path, "polar", table, schema)
    missing = sorted(set(schema) - set(table))
    if missing:
        raise ScenarioError(f"{path}: polar needs {', '.join(repr(k) for k in missing)}")
    return check_polar_gains(table["k_rho"], table["k_alpha"], table["k_beta"])
