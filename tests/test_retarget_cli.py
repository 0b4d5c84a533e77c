"""``qpik retarget``: one output per clip, the metrics table and CSV, a bad clip named while the
others finish (exit 1), bad input before anything runs (exit 2)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from test_render import needs_gl

import qpik
from qpik.experiments.cli import main

pytest.importorskip("pybullet_data", reason="the DeepMimic clips come with pybullet")


@pytest.fixture(scope="module")
def walk() -> Path:
    return next(c for c in qpik.retarget.deepmimic_clips() if c.stem == "humanoid3d_walk")


def _retarget(*args: object) -> int:
    return main(["retarget", *map(str, args), "--no-progress"])


def test_each_clip_gives_an_output_and_a_row_and_a_bad_one_is_named(
    walk: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "broken.txt"
    bad.write_text('{"Frames": [[1, 2')
    out = tmp_path / "out"
    out.mkdir()
    code = _retarget(
        bad, walk, "--robot", "humanoid", "--map", "deepmimic_to_humanoid", "--out", out
    )
    printed = capsys.readouterr()
    assert code == 1
    assert "broken" in printed.err and "not valid JSON" in printed.err
    assert "humanoid3d_walk" in printed.out and "position_error_mean [mm]" in printed.out
    robot = qpik.retarget.RobotMotion.load(out / "humanoid3d_walk.npz")
    assert robot.qpos.shape[1] == qpik.load_robot("humanoid").nq
    with (out / "metrics.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert [row["clip"] for row in rows] == ["humanoid3d_walk"]
    assert float(rows[0]["range_excess"]) == 0.0 and float(rows[0]["floor_penetration"]) < 0.01
    assert np.isfinite(float(rows[0]["frames_per_second"]))


def test_every_clip_retargeted_exits_0_at_a_requested_rate(walk: Path, tmp_path: Path) -> None:
    code = _retarget(
        walk,
        "--robot",
        "humanoid",
        "--map",
        "deepmimic_to_humanoid",
        "--out",
        tmp_path,
        "--fps",
        20,
    )
    assert code == 0
    robot = qpik.retarget.RobotMotion.load(tmp_path / "humanoid3d_walk.npz")
    assert robot.fps == 20.0


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--robot", "nowhere", "nowhere"),
        ("--map", "nowhere", "nowhere"),
        ("--out", "missing", "not a folder"),
    ],
)
def test_bad_input_exits_2_before_anything_runs(
    walk: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    option: str,
    value: str,
    message: str,
) -> None:
    given = {"--robot": "humanoid", "--map": "deepmimic_to_humanoid", "--out": str(tmp_path)}
    given[option] = str(tmp_path / value) if option == "--out" else value
    code = _retarget(walk, *(item for pair in given.items() for item in pair))
    assert code == 2
    assert message in capsys.readouterr().err


@needs_gl
def test_render_writes_the_source_beside_the_robot(walk: Path, tmp_path: Path) -> None:
    from PIL import Image

    short = qpik.retarget.load_motion(walk).slice(0, 4).save(tmp_path / "humanoid3d_walk.npz")
    out = tmp_path / "out"
    out.mkdir()
    code = _retarget(
        short, "--robot", "humanoid", "--map", "deepmimic_to_humanoid", "--out", out, "--render"
    )
    assert code == 0
    with Image.open(out / "humanoid3d_walk.gif") as picture:
        assert picture.size == (640, 240) and picture.n_frames == 4


def test_ray_gives_the_serial_outputs(walk: Path, tmp_path: Path) -> None:
    ray = pytest.importorskip("ray", reason="--ray needs the ray extra")
    pytest.importorskip("qpik.distributed", reason="--ray runs on qpik.distributed")
    serial, parallel = tmp_path / "serial", tmp_path / "ray"
    serial.mkdir()
    parallel.mkdir()
    common = ["--robot", "humanoid", "--map", "deepmimic_to_humanoid", "--fps", 15]
    assert _retarget(walk, *common, "--out", serial) == 0
    try:  # the local cluster --ray started, shut down so later tests have the cores
        assert _retarget(walk, *common, "--out", parallel, "--ray") == 0
    finally:
        ray.shutdown()
    ours = qpik.retarget.RobotMotion.load(serial / "humanoid3d_walk.npz")
    theirs = qpik.retarget.RobotMotion.load(parallel / "humanoid3d_walk.npz")
    np.testing.assert_array_equal(ours.qpos, theirs.qpos)
