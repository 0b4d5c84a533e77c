"""The qpik command: the main job, one-line errors (exit code 2) for bad scenario files and
output paths, exit codes, --version, list, bundled scenarios, relative paths, warnings and the
progress bar."""

from __future__ import annotations

import importlib.metadata
import io
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import qpik
from qpik.experiments import progress
from qpik.experiments.cli import main
from qpik.experiments.compare import summarize
from qpik.experiments.scenario import MAX_SCENARIO_BYTES, Scenario, load_scenario
from qpik.experiments.viewer import Teleoperation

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
        ("robot = 'panda'\nsteps = 'many'\ntasks = []", "steps must be an int, got 'many'"),
        ("robot = 'panda'\nsteps = 10000000000\ntasks = []", "steps must be an int from 0 to"),
        ("robot = 'panda'\nmethod = 'newton'\ntasks = []", "method must be one of"),
        ("robot = 'panda'\nsolver = 'gurobi'\ntasks = []", "'gurobi' is not installed"),
        (
            "robot = 'panda'\n[[tasks]]\ntype = 'pos'\nframe = 'ee'\nposition = [0, 0, 0]",
            "'pose', 'posture', 'relative_pose'], got 'pos' (did you mean 'pose'?)",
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
            "no joint named 'elbow'",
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


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"qpik {qpik.__version__}\n"
    assert importlib.metadata.version("qpik") == qpik.__version__


def test_list_names_the_bundled_robots_and_scenarios(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    robots, scenarios = out.split("\n\n")
    assert [line.strip() for line in robots.splitlines()[1:]] == qpik.bundled_robots()
    files = sorted((ROOT / "tasks").glob("*.toml"))
    assert len(scenarios.splitlines()) == 1 + len(files)
    for path, line in zip(files, scenarios.splitlines()[1:], strict=True):
        name, description = line.split(maxsplit=1)
        assert name == path.stem
        assert description == tomllib.loads(path.read_text())["description"]


def test_run_finds_a_bundled_scenario_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "panda_reach"]) == 0
    assert f"scenario:        {MAIN_JOB} " in capsys.readouterr().out
    assert main(["run", "panda_rech"]) == 2
    err = capsys.readouterr().err
    assert "no bundled scenario of that name; bundled: diffdrive_goal_behind," in err
    assert "panda_reach" in err


def test_run_exits_1_when_it_does_not_converge(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(ROOT / "tasks" / "planar_2link_unreachable.toml")]) == 1
    captured = capsys.readouterr()
    assert "converged:       no" in captured.out
    assert captured.err == ""


def test_compare_exit_code_follows_the_scenarios_own_method(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "short.toml"  # qp converges in 17 steps, the transpose method does not
    path.write_text(MAIN_JOB.read_text().replace("steps = 1000", "steps = 30"))
    assert main(["compare", str(path), "--methods", "transpose,qp"]) == 0
    table = capsys.readouterr().out
    assert re.search(r"^transpose +no ", table, re.MULTILINE)
    assert re.search(r"^qp +yes ", table, re.MULTILINE)
    assert main(["compare", str(path), "--methods", "transpose,dls"]) == 1, "the first row"
    path.write_text(path.read_text().replace('method = "qp"', 'method = "transpose"'))
    assert main(["compare", str(path), "--methods", "qp,transpose"]) == 1


@pytest.mark.parametrize(
    ("where", "message"),
    [
        ("missing/table.csv", "the folder '{tmp}/missing' does not exist"),
        ("folder.csv", "it is a folder"),
        ("table.txt", "the file name must end in .csv"),
    ],
)
def test_output_paths_are_checked_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str, message: str
) -> None:
    (tmp_path / "folder.csv").mkdir()
    csv = tmp_path / where
    assert main(["compare", str(MAIN_JOB), "--csv", str(csv)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "", "nothing ran"
    assert captured.err.startswith("qpik: error: cannot write ")
    assert message.format(tmp=tmp_path) in captured.err
    assert captured.err.count("\n") == 1


def test_compare_writes_the_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "table.csv"
    assert main(["compare", "planar_2link_seed", "--methods", "qp,dls", "--csv", str(csv)]) == 0
    assert csv.read_text().splitlines()[0].startswith("method,converged,")
    assert len(csv.read_text().splitlines()) == 3


def test_a_relative_robot_path_is_taken_from_the_scenarios_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "project" / "scenarios"
    (folder / "models").mkdir(parents=True)
    shutil.copy(ROOT / "robots" / "planar_2link.xml", folder / "models" / "arm.xml")
    scenario = (ROOT / "tasks" / "planar_2link_seed.toml").read_text()
    (folder / "seed.toml").write_text(
        scenario.replace('robot = "planar_2link"', 'robot = "models/arm.xml"')
    )
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    assert main(["run", str(Path("project") / "scenarios" / "seed.toml")]) == 0
    assert "robot models/arm.xml" in capsys.readouterr().out
    scenario = load_scenario(folder / "seed.toml")
    assert scenario.model.nq == 2
    assert scenario.robot_source == folder / "models" / "arm.xml"
    assert Teleoperation(scenario).model.nq == 2, "qpik view finds it too"


def test_a_start_outside_the_ranges_is_a_warning_printed_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "outside.toml"
    start = "start = [0.0, -0.785, 0.0, 0.1, 0.0, 1.571, 0.785]\n"  # joint4 above its range
    path.write_text(start + MAIN_JOB.read_text())
    code = main(["run", str(path)])
    captured = capsys.readouterr()
    assert code == 0, captured.out
    assert captured.err.count("qpik: warning:") == 1
    assert "q is outside the range of 1 joint: joint4 = 0.1 (range [-3.072, -0.0698])" in (
        captured.err
    )
    assert captured.err.count("\n") == 1
    assert main(["compare", str(path), "--methods", "qp,dls"]) in (0, 1)
    assert capsys.readouterr().err.count("qpik: warning:") == 1


def test_no_progress_bar_unless_stderr_is_a_terminal_or_asked(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert main(["run", str(MAIN_JOB)]) == 0
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(progress, "FIRST_DRAW", 0.0)  # draw on the first step, however fast
    assert main(["run", str(MAIN_JOB), "--progress"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("\rqp [") and "step 1/1000, error " in err
    assert err.endswith("\r"), "the bar wipes its line before the summary"
    assert main(["compare", str(MAIN_JOB), "--methods", "qp,dls", "--progress"]) == 0
    err = capsys.readouterr().err
    assert "\rqp (1/2) [" in err and "\rdls (2/2) [" in err


def test_progress_bar_redraws_at_most_a_few_times_a_second() -> None:
    now = [0.0]
    stream = io.StringIO()
    bar = progress.ProgressBar(10_000, stream=stream, clock=lambda: now[0])
    bar.start("qp")
    for k in range(1, 10_001):  # 10 000 steps of 1 ms: 10 s
        now[0] += 1e-3
        bar(k, (1e-3, 2e-3))
    drawn = (10.0 - progress.FIRST_DRAW) / progress.REDRAW_INTERVAL + 1
    assert bar.redraws == pytest.approx(drawn, abs=1)
    assert stream.getvalue().count("\r") == bar.redraws
    assert "\n" not in stream.getvalue()
    assert "qp [####################" in stream.getvalue()
    bar.start("dls")  # a second row draws on its first step, then every 0.25 s again
    bar(1, (1.0, 1.0))
    assert (
        stream.getvalue()
        .rstrip(" ")
        .endswith(
            "dls [" + "." * progress.BAR_WIDTH + "] step 1/10000, error 1.00e+00 m 1.00e+00 rad"
        )
    )
    bar.finish()
    assert stream.getvalue().endswith("\r")
    assert progress.wanted(None, io.StringIO()) is False
    assert progress.wanted(True, io.StringIO()) is True


def test_a_step_that_fails_exits_1_with_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def fail(*args: object, **kwargs: object) -> None:
        raise qpik.NoSolutionFound(None, "daqp", "infeasible")

    monkeypatch.setattr(Scenario, "run", fail)
    assert main(["run", str(MAIN_JOB)]) == 1
    assert (
        capsys.readouterr().err
        == "qpik: run failed: 'daqp' found no solution (status: infeasible)\n"
    )


def test_endless_files_and_unwritable_outputs_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "/dev/zero"]) == 2
    assert "not a regular file" in capsys.readouterr().err
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # no writer: reading it would wait for ever
    assert main(["run", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err
    large = tmp_path / "large.toml"
    large.write_text("#" * MAX_SCENARIO_BYTES + "\n")
    assert main(["run", str(large)]) == 2
    assert "larger than" in capsys.readouterr().err
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    assert main(["run", str(deep)]) == 2
    err = capsys.readouterr().err
    assert "nested too deeply" in err and len(err.splitlines()) == 1
    seed = str(ROOT / "tasks" / "planar_2link_seed.toml")
    missing = tmp_path / "missing" / "out"
    for option in ("--csv", "--plot"):
        assert main(["compare", seed, "--methods", "qp", option, str(missing)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("qpik: error: cannot write") and len(err.splitlines()) == 1


def test_a_closed_pipe_ends_the_output_quietly() -> None:
    qpik_script = shutil.which("qpik")
    if qpik_script is None:
        pytest.skip("the qpik console script is not on PATH (install the package with pip)")
    listing = subprocess.Popen(
        [qpik_script, "list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert listing.stdout is not None
    listing.stdout.close()  # the reader goes away before qpik writes
    _, err = listing.communicate()
    assert listing.returncode == 0 and b"Traceback" not in err, err


def test_a_bad_mujoco_gl_is_a_warning_not_a_traceback() -> None:
    """MuJoCo will not import under a MUJOCO_GL it does not know; inverse kinematics draws
    nothing, so qpik drops the variable, warns, and runs."""
    environment = {**os.environ, "MUJOCO_GL": "no-such-backend"}
    command = [sys.executable, "-c", "from qpik.experiments.cli import main; main(['list'])"]
    done = subprocess.run(command, capture_output=True, text=True, env=environment, check=False)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert "IgnoredEnvironment: MUJOCO_GL='no-such-backend'" in done.stderr
    assert "panda" in done.stdout
