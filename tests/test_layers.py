"""The package's layers: no import cycle anywhere in qpik/, a short top level, and the default
path without qpsolvers."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "qpik"

TOP_LEVEL = 17
"""At most this many modules side by side in qpik/ (``__init__`` and the compiled extension
``_core`` included); the rest live in subpackages by layer."""


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, modules: set[str]) -> set[str]:
    """The qpik modules ``path`` imports, at module level or inside functions (``TYPE_CHECKING``
    blocks too): each ``from X import name`` is an edge to ``X.name`` where that is a module,
    else to ``X``."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name.startswith("qpik"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if not source.startswith("qpik"):
                continue
            for alias in node.names:
                target = f"{source}.{alias.name}"
                found.add(target if target in modules else source)
    return {target for target in found if target in modules and target != name}


def graph() -> dict[str, set[str]]:
    paths = sorted(PACKAGE.rglob("*.py"))
    extensions = {module_name(path) for path in PACKAGE.rglob("*.pyi")}  # the compiled core
    modules = {module_name(path) for path in paths} | extensions
    return {module_name(path): imports(path, modules) for path in paths}


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """A cycle ``[a, b, ..., a]`` of ``edges`` by depth-first search, or None."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for target in sorted(edges.get(node, ())):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target]
            if target not in state and (cycle := visit(target)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_cycle_finder_finds_a_cycle() -> None:
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycle(edges) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_the_walk_sees_relative_and_function_level_imports() -> None:
    edges = graph()
    assert "qpik.qp.types" in edges["qpik.qp.hierarchy"]  # from .types import Solution
    assert "qpik.render" in edges["qpik.experiments.artifacts"]  # inside a function
    assert "qpik.se3" in edges["qpik.tasks.pose"]  # from .. import se3


def test_no_import_cycle_in_qpik() -> None:
    cycle = find_cycle(graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or ())


def test_mobile_bases_sit_below_tasks_and_limits() -> None:
    """Before, ``mobile.planar_base`` took its joint helper from ``limits.limit`` while
    ``limits.diff_drive`` took the base's joints from ``mobile``."""
    edges = graph()
    crossing = {
        (module, imported)
        for module, imported_set in edges.items()
        if module.startswith("qpik.mobile")
        for imported in imported_set
        if imported.startswith(("qpik.limits", "qpik.tasks"))
    }
    assert not crossing, crossing


def test_the_top_level_is_short() -> None:
    top = sorted(
        {path.name.split(".")[0] for path in PACKAGE.iterdir() if path.suffix in (".py", ".pyi")}
    )
    assert len(top) <= TOP_LEVEL, top


def test_a_compiled_step_does_not_import_qpsolvers() -> None:
    """Nor scipy.optimize (0.4 s), which only a ComPolygonLimit's construction needs."""
    script = """
import sys
import qpik
model = qpik.load_robot("panda")
config = qpik.Configuration(model)
task = qpik.PoseTask("ee", "site")
task.set_target(config.frame_pose("ee", "site"))
result = qpik.step(config, [task], dt=0.01, limits=[qpik.JointPositionLimit(model)])
assert qpik.compiled.AVAILABLE
heavy = ("qpsolvers", "proxsuite", "scipy.optimize")
loaded = sorted(name for name in heavy if name in sys.modules)
print(loaded)
"""
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]", run.stdout
