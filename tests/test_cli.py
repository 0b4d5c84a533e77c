"""The qpik command: the main job, and one-line errors (exit code 2) for bad scenario files."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import qpik
from qpik.experiments.cli import main
from qpik.experiments.compare import summarize
from qpik.experiments.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
MAIN_JOB = ROOT / "tasks" / "panda_reach.toml"


def test_main_job_converges_within_limits(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(MAIN_JOB)]) == 0
    out = capsys.readouterr().out
    assert "converged:       yes" in out
    assert "range viol [rad]: 0.000e+00" in out
    assert "speed/lim:       1.000e+00" in out
    assert "method qp, solver daqp" in out


def test_method_override_reports_ignored_limits(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(MAIN_JOB), "--method", "pinv"]) == 0
    out = capsys.readouterr().out
    assert "(limits ignored)" in out
    ratio = float(out.split("speed/lim: ")[1].split()[0])
    assert ratio > 1.01, "pinv's first step outruns the Panda's speed limits"


def test_summary_figures_come_from_the_run() -> None:
    scenario = load_scenario(MAIN_JOB)
    result = scenario.run()
    summary = summarize(scenario, result)
    final = scenario.tasks[0].error(qpik.Configuration(scenario.model, result.q))
    assert summary.position_error == pytest.approx(np.linalg.norm(final[:3]), abs=1e-15)
    assert summary.orientation_error == pytest.approx(np.linalg.norm(final[3:]), abs=1e-15)
    assert summary.iterations == len(result.displacements)
    assert summary.mean_step_time == pytest.approx(np.mean(result.step_times))


def test_console_script_is_installed() -> None:
    qpik = shutil.which("qpik")
    if qpik is None:
        pytest.skip("the qpik console script is not on PATH (install the package with pip)")
    done = subprocess.run([qpik, "run", str(MAIN_JOB)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "converged:       yes" in done.stdout


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("robot = 'panda'\ntasks = [", "not valid TOML"),
        ("tasks = []", "missing required key 'robot'"),
        ("robot = 'panda'\ntasks = []", "tasks must include one with a goal"),
        ("robot = 'pand'\ntasks = []", "no bundled robot 'pand'"),
        ("robot = 'panda'\nstpes = 10\ntasks = []", "unknown key 'stpes' (did you mean 'steps'?)"),
        ("robot = 'panda'\ndt = 'fast'\ntasks = []", "dt must be a float"),
        ("robot = 'panda'\ndt = -1.0\ntasks = []", "dt must be > 0"),
        ("robot = 'panda'\nmethod = 'newton'\ntasks = []", "method must be one of"),
        ("robot = 'panda'\nsolver = 'gurobi'\ntasks = []", "'gurobi' is not installed"),
        (
            "robot = 'panda'\n[[tasks]]\ntype = 'pos'\nframe = 'ee'\nposition = [0, 0, 0]",
            "tasks[0].type must be one of ['base_heading', 'pose', 'posture'], got 'pos' "
            "(did you mean 'pose'?)",
        ),
        (
            "robot = 'panda'\n[[tasks]]\ntype = 'pose'\nframe = 'tool'\nposition = [0, 0, 0]",
            "no site named 'tool'; its sites are: 'ee'",
        ),
        (
            "robot = 'panda'\n[[tasks]]\ntype = 'pose'\nframe = 'ee'\nposition = [0, 0]",
            "shape (3,)",
        ),
        (
            "robot = 'panda'\n[[tasks]]\ntype = 'pose'\nframe = 'ee'\nposition = [0, 0, 0]\n"
            "gian = 1.0",
            "unknown key tasks[0].'gian' (did you mean 'gain'?)",
        ),
        (
            "robot = 'panda'\n[[tasks]]\ntype = 'pose'\nframe = 'ee'\nposition = [0, 0, 0]\n"
            "[[limits]]\ntype = 'joint_velocity'\n"
            "max_velocity = {elbow = 1.0}",
            "no hinge or slide joint named 'elbow'",
        ),
    ],
)
def test_bad_scenarios_exit_2_with_a_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert message in captured.err
    assert str(path) in captured.err
    assert "Traceback" not in captured.err
    assert captured.err.count("\n") == 1


def test_missing_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(tmp_path / "nowhere.toml")]) == 2
    assert "cannot read the file" in capsys.readouterr().err


def test_base_rows_on_a_scenario_without_a_base_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", str(MAIN_JOB), "--methods", "qp,polar"]) == 2
    assert "polar row needs a base_heading task" in capsys.readouterr().err
    assert main(["compare", str(MAIN_JOB), "--methods", "holonomic"]) == 2
    assert "holonomic row needs a diff_drive limit" in capsys.readouterr().err


def test_errors_inside_a_task_or_limit_name_where_they_are(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(
        "robot = 'panda'\n[[tasks]]\ntype = 'pose'\nframe = 'ee'\nposition = [0, 0, 0]\n"
        "position_cost = -1.0"
    )
    assert main(["run", str(path)]) == 2
    assert "tasks[0]: position_cost must be >= 0" in capsys.readouterr().err
    path.write_text(
        "robot = 'panda'\nstart = [0, 0]\n"
        "[[tasks]]\ntype = 'pose'\nframe = 'ee'\nposition = [0, 0, 0]"
    )
    assert main(["run", str(path)]) == 2
    assert "start: q must have shape (7,)" in capsys.readouterr().err


def test_non_utf8_file_and_empty_speed_mapping(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "latin.toml"
    path.write_bytes(b'robot = "panda"\n# \xff\xfe\n')
    assert main(["run", str(path)]) == 2
    assert "not UTF-8" in capsys.readouterr().err
    path.write_text(
        MAIN_JOB.read_text().replace(
            'type = "joint_velocity"', 'type = "joint_velocity"\nmax_velocity = {}'
        )
    )
    assert main(["run", str(path)]) == 0
    assert "converged:       yes" in capsys.readouterr().out


def test_endless_files_and_unwritable_outputs_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "/dev/zero"]) == 2
    assert "larger than" in capsys.readouterr().err
    seed = str(ROOT / "tasks" / "planar_2link_seed.toml")
    missing = tmp_path / "missing" / "out"
    for option in ("--csv", "--plot"):
        assert main(["compare", seed, "--methods", "qp", option, str(missing)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("qpik: error: cannot write") and len(err.splitlines()) == 1
