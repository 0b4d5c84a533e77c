"""Each benchmark's write path, on its quick run: it prints its table and writes the same text
into the folder ``--out`` names, headed by its command, with the columns of the table the docs
include from ``docs/_generated`` (what native libraries print themselves, osqp's "Polishing not
needed", reaches the terminal only). Skipped where benchmarks/ is absent (the sdist leaves it
out)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
GENERATED = ROOT / "docs" / "_generated"
QUICK = {
    "acceleration": ["--quick"],
    "batch_speed": ["--quick"],
    "collision_margin": ["--quick"],
    "hard_steps": ["--quick"],
    "ray_speed": ["--quick"],
    "reliability": ["--quick"],
    "retarget": ["--quick"],
    "soak": ["--quick"],
    "solve_rate": ["--quick", "--targets", "20"],
    "step_floor": ["--quick"],
    "step_speed": ["--quick"],
    "strict_backends": ["--quick", "--scenario", "panda_hand_over_elbow.toml"],
    "strict_speed": ["--quick"],
    "tuning_speed": ["--quick"],
    "task_cost": ["--quick"],
    "track_speed": ["--quick"],
}
"""Each script that writes a table into docs/_generated, and its shortest run."""

pytestmark = pytest.mark.skipif(not BENCHMARKS.is_dir(), reason="benchmarks/ is not here")


def run(script: str, arguments: list[str], out: Path) -> str:
    command = [sys.executable, str(BENCHMARKS / f"{script}.py"), *arguments, "--out", str(out)]
    done = subprocess.run(command, capture_output=True, text=True, check=False, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def header_row(text: str) -> str:
    return next(line for line in text.splitlines() if line.startswith(("|", "method ")))


def test_every_table_in_the_docs_has_its_script() -> None:
    scripts = {path.stem for path in GENERATED.glob("*.md") if not path.stem.startswith("compare_")}
    assert scripts == set(QUICK)


@pytest.mark.parametrize("script", sorted(QUICK))
def test_a_quick_run_writes_what_it_prints_with_the_docs_columns(
    script: str, tmp_path: Path
) -> None:
    printed = run(script, QUICK[script], tmp_path)
    written = (tmp_path / f"{script}.md").read_text()
    command = " ".join(["python", f"benchmarks/{script}.py", *QUICK[script]])
    assert written.startswith(f"`{command}`: ")
    lines, shown = written.removeprefix(f"`{command}`: ").splitlines(), iter(printed.splitlines())
    assert all(line in shown for line in lines), "the file is what was printed, in order"
    rows = [line for line in printed.splitlines() if line.startswith("|")]
    assert rows == [line for line in lines if line.startswith("|")] and len(rows) > 2
    assert header_row(written) == header_row((GENERATED / f"{script}.md").read_text())


def test_compare_tables_writes_the_command_and_its_table(tmp_path: Path) -> None:
    printed = run("compare_tables", ["--scenario", "planar_2link_seed"], tmp_path)
    written = (tmp_path / "compare_planar_2link_seed.md").read_text()
    assert printed == written + "\n"
    assert written.startswith("```bash\nqpik compare tasks/planar_2link_seed.toml\n```\n")
    seeded = (GENERATED / "compare_planar_2link_seed.md").read_text()
    assert header_row(written) == header_row(seeded)
    assert len(written.splitlines()) == len(seeded.splitlines())  # one row per method
    assert {path.name for path in tmp_path.iterdir()} == {"compare_planar_2link_seed.md"}
