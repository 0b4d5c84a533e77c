"""Reachability maps (qpik.reachability_map, qpik reach): the planar arm's annulus exactly, the
Panda's voxels as single solves find them, a well-spread orientation set, files that round-trip,
and bad input refused with exit 2."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import qpik
from qpik.experiments import progress
from qpik.experiments.cli import main
from qpik.experiments.reach import SOLVE_OPTIONS, orientation_set, plan_map, solve_map

L1, L2 = 2.0, 2.5
"""The planar arm's links (robots/planar_2link.xml): it reaches the annulus |L1 − L2| ≤ r ≤
L1 + L2 about its base."""


def test_the_planar_arm_reaches_its_annulus_and_nothing_beyond() -> None:
    reach_map = qpik.reachability_map("planar_2link", "ee", grid=0.5, orientations=0)
    assert reach_map.reach == pytest.approx(L1 + L2)
    assert len(reach_map.z) == 1  # the arm never leaves its plane: one layer
    x, y = np.meshgrid(reach_map.x, reach_map.y, indexing="ij")
    radius = np.hypot(x, y)[:, :, None]
    inside = (radius >= abs(L1 - L2) + 1e-6) & (radius <= L1 + L2 - 1e-6)
    outside = (radius < abs(L1 - L2) - 1e-6) | (radius > L1 + L2 + 1e-6)
    assert inside.sum() > 200
    np.testing.assert_array_equal(reach_map.index[inside], 1.0)
    np.testing.assert_array_equal(reach_map.index[outside], 0.0)


def test_each_voxel_holds_what_a_single_solve_of_its_pose_finds() -> None:
    """The map's bookkeeping: pose ``v K + k`` is voxel ``v`` (in the order of ``within``) in
    orientation ``k``, solved from the start configuration with its seed."""
    plan = plan_map("panda", "ee", grid=0.3, orientations=4)
    reach_map = solve_map(plan)
    assert 0 < reach_map.index[reach_map.within].mean() < 1
    voxels = np.argwhere(reach_map.within)
    model = qpik.load_robot("panda")
    task = qpik.PoseTask("ee", "site")
    limits = [qpik.JointPositionLimit(model)]
    for number in np.random.default_rng(0).choice(len(plan.targets), 12, replace=False):
        v, k = divmod(int(number), 4)
        centre = [axis[i] for axis, i in zip(plan.axes, voxels[v], strict=True)]
        target = qpik.pose(centre, reach_map.orientations[k])
        np.testing.assert_allclose(plan.targets[number], target, atol=1e-12)
        task.set_target(target)
        single = qpik.solve(
            qpik.Configuration(model), [task], limits, seed=int(plan.seeds[number]), **SOLVE_OPTIONS
        )
        assert reach_map.reached[(*voxels[v], k)] == single.converged
    home = qpik.Configuration(model).frame_pose("ee")[:3, 3]
    assert reach_map.index[reach_map.voxel(home)] > 0


def test_the_orientations_are_unit_spread_and_repeatable() -> None:
    quaternions = orientation_set(50)
    s, psi = 7.5, 1.533751168755204288118041  # entry 7 by the docstring's formula
    a, b, r = 2 * np.pi * s / np.sqrt(2), 2 * np.pi * s / psi, np.sqrt(s / 50)
    other = np.sqrt(1 - s / 50)
    formula = [r * np.sin(a), r * np.cos(a), other * np.sin(b), other * np.cos(b)]
    np.testing.assert_allclose(np.abs(quaternions[7] @ formula), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(quaternions, axis=1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(quaternions, orientation_set(50))
    cosine = np.abs(quaternions @ quaternions.T)
    np.fill_diagonal(cosine, 0.0)
    nearest = 2 * np.arccos(np.clip(cosine.max(axis=1), 0, 1))  # angle to the nearest [rad]
    assert nearest.min() > 0.5  # 50 random rotations come within ~0.3 rad of each other


def test_a_map_round_trips_through_npz_and_plots(tmp_path: Path) -> None:
    reach_map = qpik.reachability_map("panda", "ee", grid=0.5, orientations=1)
    reach_map.save(tmp_path / "map.npz")
    loaded = qpik.ReachMap.load(tmp_path / "map.npz")
    for name, value in vars(reach_map).items():
        np.testing.assert_array_equal(getattr(loaded, name), value, name)
    loaded.plot(tmp_path / "map.png")
    assert (tmp_path / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_grid_too_fine_is_refused_with_one_that_fits() -> None:
    with pytest.raises(qpik.InvalidParameter, match="more than 100000") as refused:
        plan_map("panda", "ee", grid=0.02, orientations=1)
    coarser = float(re.search(r"a grid of ([0-9.]+) m", str(refused.value)).group(1))  # type: ignore[union-attr]
    assert plan_map("panda", "ee", grid=coarser, orientations=1).within.sum() <= 100_000


@pytest.mark.parametrize(
    ("robot", "frame", "grid", "error", "message"),
    [
        ("panda", "ee", 0.0, qpik.InvalidParameter, "grid must be > 0"),
        ("panda", "nose", 0.1, qpik.InvalidFrame, "no site, body or geom named 'nose'"),
        ("humanoid", "head", 0.1, qpik.InvalidParameter, "needs a fixed base"),
        ("no_such_robot", "ee", 0.1, qpik.UnknownRobot, "no bundled robot"),
    ],
)
def test_bad_input_is_refused(
    robot: str, frame: str, grid: float, error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        plan_map(robot, frame, grid=grid)


def test_qpik_reach_writes_the_map_and_its_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(progress, "FIRST_DRAW", 0.0)
    out, png = tmp_path / "map.npz", tmp_path / "map.png"
    arguments = ["planar_2link", "--frame", "ee", "--grid", "1", "--orientations", "0"]
    code = main(["reach", *arguments, "--out", str(out), "--plot", str(png), "--progress"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "solve " in captured.err  # the bar, counting solves
    assert "within reach" in captured.out and str(out) in captured.out
    assert qpik.ReachMap.load(out).index.max() == 1.0
    assert png.stat().st_size > 0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["nobot", "--frame", "ee"], "no bundled robot"),
        (["panda", "--frame", "nose"], "no site, body or geom named 'nose'"),
        (["panda", "--frame", "ee", "--grid", "-1"], "grid must be > 0"),
        (["panda", "--frame", "ee", "--grid", "0.005"], "use a grid of"),
        (["panda", "--frame", "ee", "--orientations", "-2"], "orientations must be"),
    ],
)
def test_qpik_reach_refuses_bad_input_with_exit_2(
    arguments: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["reach", *arguments, "--out", str(tmp_path / "map.npz")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "map.npz").exists()


def test_qpik_reach_refuses_an_output_it_cannot_write(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["reach", "panda", "--frame", "ee", "--out", str(tmp_path / "map.txt")]) == 2
    assert "must end in .npz" in capsys.readouterr().err
