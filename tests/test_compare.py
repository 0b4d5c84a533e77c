"""qpik compare: the stories the scenario files tell hold with margins; the table is measured."""

from __future__ import annotations

import csv
import io
import itertools
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import TASKS

import qpik
from qpik.experiments.cli import main
from qpik.experiments.compare import Comparison, compare
from qpik.experiments.scenario import load_scenario
from qpik.qp.damping import AdaptiveDamping


@pytest.fixture(scope="module")
def seed() -> Comparison:
    return compare(TASKS / "planar_2link_seed.toml")


@pytest.fixture(scope="module")
def unreachable() -> Comparison:
    return compare(TASKS / "planar_2link_unreachable.toml")


@pytest.fixture(scope="module")
def joint_limit() -> Comparison:
    return compare(TASKS / "panda_joint_limit.toml")


@pytest.fixture(scope="module")
def singularity() -> Comparison:
    return compare(TASKS / "ur5e_singularity.toml", ["qp", "dls", "pinv", "qp+adaptive"])


def rows(comparison: Comparison) -> dict[str, qpik.RunSummary]:
    return {row.method: row for row in comparison.rows}


def test_seed_example_every_method_converges(seed: Comparison) -> None:
    assert [row.method for row in seed.rows] == ["qp", "dls", "pinv", "transpose"]
    for row in seed.rows:
        assert row.converged and row.position_error < 1e-4
    by = rows(seed)
    assert by["qp"].iterations == by["dls"].iterations  # same damping, no limits: the same steps
    assert by["transpose"].iterations > by["pinv"].iterations


def test_unreachable_pinv_blows_up_while_dls_and_qp_settle(unreachable: Comparison) -> None:
    # Where the pseudoinverse lands is chaotic (it changes with MuJoCo's version): assert what it
    # must do, not where it ends. Near the singular stretched pose its steps grow without bound
    # and move the hand away from the target; DLS and the QP never do, and come to rest.
    by = rows(unreachable)
    runs = dict(zip((row.method for row in unreachable.rows), unreachable.runs, strict=True))
    closest = np.hypot(5.0, 1.0) - 4.5
    start_error = runs["qp"].error_history[0][0]
    for method in ("qp", "dls"):
        assert by[method].position_error == pytest.approx(closest, abs=1e-3)
        assert by["pinv"].max_step_norm >= 10 * by[method].max_step_norm
        assert max(error[0] for error in runs[method].error_history) <= start_error + 1e-9
        assert np.linalg.norm(runs[method].displacements[-10:], axis=1).max() < 1e-6
    assert by["qp"].measures["range viol [rad]"] <= 1e-9
    assert not by["pinv"].converged
    assert max(error[0] for error in runs["pinv"].error_history) > start_error + 1.0


def test_joint_limit_pinv_leaves_the_ranges_and_the_qp_does_not(joint_limit: Comparison) -> None:
    by = rows(joint_limit)
    assert by["pinv"].measures["range viol [rad]"] > 0.05
    assert by["qp"].measures["range viol [rad]"] <= 1e-9
    assert by["qp"].measures["speed/lim"] <= 1.0 + 1e-9
    assert by["qp"].converged, "the QP finds another solution inside the ranges"
    assert "joint6 lower (JointPositionLimit)" in by["qp"].binding_limits
    assert by["pinv"].binding_limits == ()


def test_singularity_pinv_step_is_ten_times_dls_and_qp(singularity: Comparison) -> None:
    by = rows(singularity)
    for method in ("qp", "dls", "qp+adaptive"):
        assert by["pinv"].max_step_norm >= 10 * by[method].max_step_norm
    assert by["qp"].min_singular_value < 0.01


def test_table_columns_are_measured_from_the_recorded_run(joint_limit: Comparison) -> None:
    model = joint_limit.scenario.model
    for row, run in zip(joint_limit.rows, joint_limit.runs, strict=True):
        q = run.trajectory
        outside = np.maximum(model.jnt_range[:, 0] - q, q - model.jnt_range[:, 1]).max()
        assert row.measures["range viol [rad]"] == pytest.approx(max(outside, 0.0), abs=1e-15)
        step = np.empty(model.nv)
        norms = []
        for before, after in itertools.pairwise(q):
            mujoco.mj_differentiatePos(model, step, 1.0, before, after)
            norms.append(np.linalg.norm(step))
        assert row.max_step_norm == pytest.approx(max(norms), rel=1e-9)
        v_max = np.array([model.numeric(f"max_velocity:joint{i}").data[0] for i in range(1, 8)])
        assert row.measures["speed/lim"] == pytest.approx(
            np.max(np.abs(run.displacements) / (v_max * joint_limit.scenario.dt)), rel=1e-12
        )
        assert row.iterations == run.iterations == len(run.step_times)
        assert row.median_step_time == pytest.approx(np.median(run.step_times))


def test_min_singular_value_is_that_of_the_pose_jacobian(singularity: Comparison) -> None:
    scenario, run = singularity.scenario, singularity.runs[0]
    config = qpik.Configuration(scenario.model)
    sigmas = []
    for q in run.trajectory[:-1]:
        config.update(q)
        sigmas.append(np.linalg.svd(scenario.tasks[0].jacobian(config), compute_uv=False).min())
    assert singularity.rows[0].min_singular_value == pytest.approx(min(sigmas), rel=1e-9)


def test_rows_convert_to_csv_and_json(seed: Comparison) -> None:
    parsed = list(csv.DictReader(io.StringIO(seed.to_csv())))
    assert [r["method"] for r in parsed] == ["qp", "dls", "pinv", "transpose"]
    assert float(parsed[0]["position_error"]) == pytest.approx(seed.rows[0].position_error)
    loaded = json.loads(seed.to_json())
    assert "speed/lim" not in loaded[0]  # the seed scenario has no speed limits
    assert loaded[0]["range viol [rad]"] == 0.0
    assert loaded[2]["iterations"] == seed.rows[2].iterations


def test_adaptive_damping_follows_its_formula() -> None:
    law = AdaptiveDamping(threshold=0.1, max_damping=0.2, min_damping=0.01)
    assert law(np.diag([1.0, 0.5])) == pytest.approx(0.01)
    assert law(np.diag([1.0, 0.0])) == pytest.approx(np.hypot(0.01, 0.2))
    sigma = 0.06
    expected = np.sqrt(0.01**2 + (1 - (sigma / 0.1) ** 2) * 0.2**2)
    assert law(np.diag([1.0, sigma])) == pytest.approx(expected)
    with pytest.raises(qpik.InvalidParameter, match="threshold"):
        AdaptiveDamping(threshold=0.0)


def test_adaptive_damping_in_a_step_ignores_the_posture_rows() -> None:
    model = qpik.load_robot("ur5e")
    q = model.key("home").qpos.copy()
    q[4] = 0.01
    config = qpik.Configuration(model, q)
    task = qpik.PoseTask("ee")
    target = config.frame_pose("ee", "site")
    target[:3, 3] += 0.05
    task.set_target(target)
    posture = qpik.PostureTask(model, cost=1.0)
    result = qpik.step(config, [task, posture], dt=0.01, damping="adaptive")
    expected = AdaptiveDamping()(task.residual(config).jacobian)
    assert result.problem.damping == pytest.approx(expected)
    assert result.problem.damping > 0.05, "near the wrist singularity the damping rises"
    with pytest.raises(qpik.InvalidParameter, match="'adaptive'"):
        qpik.step(config, [task], dt=0.01, damping="smart")  # type: ignore[arg-type]


def test_cli_compare_prints_the_table_and_writes_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rows.csv"
    assert main(["compare", str(TASKS / "planar_2link_seed.toml"), "--csv", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.count("yes") == 4 and "transpose" in printed
    assert out.read_text().startswith("method,converged,iterations")
    pytest.importorskip("matplotlib", reason="plots need the 'plot' extra (matplotlib)")
    png = tmp_path / "runs.png"
    arguments = ["compare", str(TASKS / "planar_2link_seed.toml"), "--methods", "qp,pinv"]
    assert main([*arguments, "--plot", str(png)]) == 0
    assert png.read_bytes().startswith(b"\x89PNG")


def test_cli_compare_rejects_bad_methods_and_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    seed_file = str(TASKS / "planar_2link_seed.toml")
    assert main(["compare", seed_file, "--methods", "qp,newton"]) == 2
    assert "unknown method 'newton'" in capsys.readouterr().err
    assert main(["compare", seed_file, "--methods", "pinv+adaptive"]) == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("robot = 'planar_2link'\n[[tasks]]\ntype = 'pose'\nframe = 'ee'\nposition = 1")
    assert main(["compare", str(bad)]) == 2
    assert "tasks[0].position must be a list" in capsys.readouterr().err


def test_every_scenario_file_loads() -> None:
    for path in sorted(TASKS.glob("*.toml")):
        assert load_scenario(path).tasks


@pytest.mark.parametrize("name", ["diffdrive_goal_behind", "diffdrive_sideways"])
def test_base_rows_holonomic_qp_and_polar(name: str) -> None:
    comparison = compare(TASKS / f"{name}.toml", ["qp", "holonomic", "polar"])
    by = rows(comparison)
    assert all(row.converged for row in comparison.rows)
    assert (
        by["qp"].measures["slip [m]"] <= 1e-9 and by["qp"].measures["wheel excess [rad/s]"] <= 1e-9
    )
    assert by["holonomic"].measures["slip [m]"] > 1e-3, "without DiffDriveBase the base slides"
    assert by["polar"].measures["slip [m]"] <= 1e-12, "the unicycle never slides"
    assert "slip" in comparison.table()


def test_polar_row_needs_a_heading_goal_and_gains() -> None:
    with pytest.raises(qpik.InvalidParameter, match="base_heading"):
        compare(TASKS / "panda_reach.toml", ["polar"])
