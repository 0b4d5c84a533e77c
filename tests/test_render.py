"""Seeing runs: offscreen frames and videos, plots of a run, qpik.pose, and the viewer's checks."""

from __future__ import annotations

import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import qpik
from qpik.experiments.cli import main
from qpik.experiments.scenario import Scenario, load_scenario
from qpik.experiments.viewer import TARGET_BODY, Teleoperation, model_with_target
from qpik.render import check_rendering

ROOT = Path(__file__).resolve().parents[1]
MAIN_JOB = ROOT / "tasks" / "panda_reach.toml"
BASE_JOB = ROOT / "tasks" / "diffdrive_sideways.toml"


def _rendering_error() -> str | None:
    try:
        check_rendering(qpik.load_robot("planar_2link"))
    except qpik.RenderingUnavailable as error:
        return str(error)
    return None


RENDERING_ERROR = _rendering_error()
needs_gl = pytest.mark.skipif(
    RENDERING_ERROR is not None, reason=f"no offscreen OpenGL here: {RENDERING_ERROR}"
)


@pytest.fixture(scope="module")
def reach() -> tuple[Scenario, qpik.SolveResult]:
    scenario = load_scenario(MAIN_JOB)
    return scenario, scenario.run()


@needs_gl
def test_frames_show_the_robot_moving(reach: tuple[Scenario, qpik.SolveResult]) -> None:
    scenario, result = reach
    ends = result.trajectory[[0, -1]]
    frames = qpik.render(scenario.model, ends, scenario.tasks, width=160, height=120)
    assert len(frames) == 2
    assert all(f.shape == (120, 160, 3) and f.dtype == np.uint8 for f in frames)
    assert frames[0].mean() > 60, "the bundled robots are lit: a first picture is not dark"
    changed = np.abs(frames[0].astype(int) - frames[1].astype(int)).max(axis=2) > 30
    assert changed.mean() > 0.005, "the arm moved between the first and the last picture"


@needs_gl
def test_targets_are_drawn_and_sizes_beyond_the_model_buffer_work() -> None:
    model = qpik.load_robot("panda")
    config = qpik.Configuration(model)
    home = config.q[None]
    target = config.frame_pose("ee", "site")
    target[:3, 3] += [0.0, 0.3, 0.0]
    plain, marked = (qpik.render(model, home, targets) for targets in ([], [target]))
    assert np.any(plain[0] != marked[0])
    big = qpik.render(model, home, width=model.vis.global_.offwidth + 2, height=10)
    assert big[0].shape == (10, model.vis.global_.offwidth + 2, 3)


def test_render_rejects_bad_input() -> None:
    model = qpik.load_robot("planar_2link")
    with pytest.raises(qpik.InvalidShape, match=r"shape \(n, 2\)"):
        qpik.render(model, np.zeros(2))
    with pytest.raises(qpik.NonFiniteValue):
        qpik.render(model, [[np.nan, 0.0]])
    with pytest.raises(qpik.InvalidParameter, match="whole number of pixels"):
        qpik.render(model, np.zeros((1, 2)), width=0)
    with pytest.raises(qpik.InvalidTarget):
        qpik.render(model, np.zeros((1, 2)), [np.zeros((4, 4))])
    with pytest.raises(qpik.InvalidParameter, match="no target yet"):
        qpik.render(model, np.zeros((1, 2)), [qpik.PoseTask("ee")])


def test_save_video_writes_gif_and_mp4_and_names_what_is_valid(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (24, 32, 3), dtype=np.uint8) for _ in range(3)]
    gif = qpik.save_video(frames, tmp_path / "clip.gif", fps=10)
    assert gif.read_bytes()[:6] == b"GIF89a"
    mp4 = qpik.save_video(frames, tmp_path / "clip.MP4", fps=10)
    assert mp4.read_bytes()[4:8] == b"ftyp"
    with pytest.raises(qpik.InvalidOutput, match=r"must end in \.gif or \.mp4"):
        qpik.save_video(frames, tmp_path / "clip.avi")
    with pytest.raises(qpik.InvalidOutput, match="does not exist"):
        qpik.save_video(frames, tmp_path / "missing" / "clip.gif")
    with pytest.raises(qpik.InvalidShape, match="at least one"):
        qpik.save_video([], tmp_path / "clip.gif")
    with pytest.raises(qpik.InvalidShape, match=r"frames\[1\]"):
        qpik.save_video([frames[0], frames[1][:10]], tmp_path / "clip.gif")
    with pytest.raises(qpik.InvalidParameter, match="fps must be > 0"):
        qpik.save_video(frames, tmp_path / "clip.gif", fps=0)


def test_pose_round_trips() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        position = rng.normal(size=3)
        quaternion = rng.normal(size=4)
        transform = qpik.pose(position, quaternion=quaternion)
        np.testing.assert_array_equal(transform[:3, 3], position)
        np.testing.assert_array_equal(transform[3], [0, 0, 0, 1])
        back = np.empty(4)
        mujoco.mju_mat2Quat(back, transform[:3, :3].flatten())
        unit = quaternion / np.linalg.norm(quaternion)
        assert min(np.abs(back - unit).max(), np.abs(back + unit).max()) < 1e-12
        again = qpik.pose(position, rotation=transform[:3, :3])
        np.testing.assert_allclose(again, transform, atol=1e-15)
    np.testing.assert_array_equal(qpik.pose([1, 2, 3])[:3, :3], np.eye(3))
    half_turn = qpik.pose([0, 0, 0], quaternion=[0, 1, 0, 0])  # MuJoCo's order: w first
    np.testing.assert_allclose(half_turn[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    task = qpik.PoseTask("ee")
    task.set_target(half_turn)
    assert task.transform_target_to_world is not None


@pytest.mark.parametrize(
    ("arguments", "error", "message"),
    [
        ({"position": [0, 0]}, qpik.InvalidShape, r"position must have shape \(3,\)"),
        ({"position": [0, 0, np.inf]}, qpik.NonFiniteValue, "position must be finite"),
        ({"position": [0, 0, 0], "quaternion": [0, 0, 0, 0]}, qpik.InvalidTarget, "non-zero"),
        ({"position": [0, 0, 0], "quaternion": [1, 0, 0]}, qpik.InvalidShape, r"\(4,\)"),
        ({"position": [0, 0, 0], "rotation": np.ones((3, 3))}, qpik.InvalidTarget, "rotation"),
        (
            {"position": [0, 0, 0], "rotation": np.diag([1.0, 1.0, -1.0])},
            qpik.InvalidTarget,
            "det",
        ),
        ({"position": [0, 0, 0], "rotation": np.eye(2)}, qpik.InvalidShape, r"\(3, 3\)"),
        (
            {"position": [0, 0, 0], "quaternion": [1, 0, 0, 0], "rotation": np.eye(3)},
            qpik.InvalidParameter,
            "not both",
        ),
    ],
)
def test_pose_rejects_bad_input(
    arguments: dict[str, object], error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        qpik.pose(**arguments)  # type: ignore[arg-type]


def test_run_plot_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.png"
    assert main(["run", str(MAIN_JOB), "--plot", str(path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "converged:       yes" in capsys.readouterr().out


def test_base_plots_for_run_and_compare(tmp_path: Path) -> None:
    for command in (["run"], ["compare", "--methods", "qp,polar"]):
        path = tmp_path / f"{command[0]}.png"
        assert main([command[0], str(BASE_JOB), *command[1:], "--plot", str(path)]) == 0
        assert path.stat().st_size > 10_000


@needs_gl
def test_render_writes_a_gif_and_compare_one_per_row(tmp_path: Path) -> None:
    path = tmp_path / "reach.gif"
    assert main(["run", str(MAIN_JOB), "--render", str(path)]) == 0
    assert path.read_bytes()[:6] == b"GIF89a"
    rows = tmp_path / "rows.gif"
    assert (
        main(["compare", str(MAIN_JOB), "--methods", "qp,dls+adaptive", "--render", str(rows)]) == 0
    )
    assert sorted(p.name for p in tmp_path.glob("rows_*.gif")) == [
        "rows_dls-adaptive.gif",
        "rows_qp.gif",
    ]


def test_no_gl_backend_exits_2_naming_the_choices(tmp_path: Path) -> None:
    if not sys.platform.startswith("linux"):
        pytest.skip("on Linux without a display glfw has no GL; elsewhere the default may work")
    env = {
        k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")
    }
    command = [sys.executable, "-m", "qpik.experiments.cli", "run", str(MAIN_JOB), "--render"]
    done = subprocess.run(
        [*command, str(tmp_path / "out.gif")], capture_output=True, text=True, env=env, check=False
    )
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""
    assert "MUJOCO_GL=egl" in done.stderr and "MUJOCO_GL=osmesa" in done.stderr
    assert done.stderr.count("\n") == 1, done.stderr


@pytest.mark.parametrize(
    ("option", "name", "message"),
    [
        ("--render", "missing/out.gif", "does not exist"),
        ("--render", "out.avi", r"must end in \.gif or \.mp4"),
        ("--plot", "missing/out.png", "does not exist"),
        ("--plot", "out.pdf", r"must end in \.png"),
    ],
)
def test_outputs_are_checked_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, name: str, message: str
) -> None:
    assert main(["run", str(MAIN_JOB), option, str(tmp_path / name)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "", "nothing ran"
    assert re.search(message, captured.err)
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err


@pytest.mark.skipif(
    os.geteuid() == 0 if hasattr(os, "geteuid") else True,
    reason="root writes into read-only folders, so the check cannot fail for root",
)
def test_a_read_only_folder_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        assert main(["compare", str(MAIN_JOB), "--plot", str(folder / "out.png")]) == 2
    finally:
        folder.chmod(stat.S_IRWXU)
    assert "is not writable" in capsys.readouterr().err


def test_view_without_a_display_exits_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["view", str(MAIN_JOB)]) == 2
    err = capsys.readouterr().err
    assert "the viewer needs a display, and DISPLAY is not set" in err
    assert err.count("\n") == 1


def test_view_with_a_display_that_does_not_open_exits_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    if not sys.platform.startswith("linux"):
        pytest.skip("DISPLAY names an X server on Linux only")
    monkeypatch.setenv("DISPLAY", ":987")  # no X server there
    assert main(["view", str(MAIN_JOB)]) == 2
    err = capsys.readouterr().err
    assert "GLFW could not open one" in err and "check DISPLAY" in err
    assert err.count("\n") == 1


def test_teleoperation_follows_the_target_body() -> None:
    scenario = load_scenario(MAIN_JOB)
    teleoperation = Teleoperation(scenario)
    model = teleoperation.model
    assert (model.nq, model.nv, model.nmocap) == (scenario.model.nq, scenario.model.nv, 1)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TARGET_BODY) > 0
    target = np.array(scenario.tasks[0].transform_target_to_world)
    target[:3, 3] += [0.05, -0.1, 0.05]
    teleoperation.move_target(target)
    for _ in range(100):
        teleoperation.tick()
    reached = teleoperation.config.frame_pose("ee", "site")
    np.testing.assert_allclose(reached[:3, 3], target[:3, 3], atol=1e-4)
    np.testing.assert_allclose(scenario.tasks[0].transform_target_to_world, target, atol=1e-12)


def test_target_body_leaves_the_kinematics_alone() -> None:
    model = qpik.load_robot("ur5e")
    with_target = model_with_target("ur5e", np.eye(4))
    q = np.random.default_rng(2).uniform(-1, 1, model.nq)
    poses = [qpik.Configuration(m, q).frame_pose("ee", "site") for m in (model, with_target)]
    np.testing.assert_allclose(poses[0], poses[1], atol=1e-12)
