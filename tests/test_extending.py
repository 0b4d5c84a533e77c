"""A task and a limit written outside qpik work in step, solve, scenario files and the reports."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
import pytest

import qpik
from qpik.experiments.compare import compare
from qpik.experiments.scenario import load_scenario


class HandHeight(qpik.Task):
    """Bring a site to a height z [m]: one row, ``z_target - z``."""

    scenario_type = "hand_height"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"site": str, "height": float, "cost": float}

    def __init__(self, site: str, height: float, cost: float = 1.0) -> None:
        super().__init__(cost, 1.0, 1)
        self.site, self.height = site, height

    def error(self, config: qpik.Configuration) -> np.ndarray:
        return np.array([self.height - config.frame_pose(self.site)[2, 3]])

    def jacobian(self, config: qpik.Configuration) -> np.ndarray:
        return config.frame_jacobian(self.site)[2:3]

    def goal_error(self, config: qpik.Configuration) -> tuple[float, float]:
        return abs(float(self.error(config)[0])), 0.0


class AbovePlane(qpik.Limit):
    """Keep a site above the plane z = height: ``-J_z Δq <= z - height`` (first order)."""

    scenario_type = "above_plane"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"site": str, "height": float}

    def __init__(self, model: mujoco.MjModel, site: str, height: float) -> None:
        super().__init__(model)
        self.site, self.height = site, height

    @property
    def name(self) -> str:
        return f"above z={self.height}"

    def inequality(self, config: qpik.Configuration, dt: float) -> qpik.Inequality:
        z = config.frame_pose(self.site)[2, 3]
        row = -config.frame_jacobian(self.site)[2:3]
        return qpik.Inequality(row, np.array([max(z - self.height, 0.0)]), (self.site,))


@pytest.fixture
def config(panda: mujoco.MjModel) -> qpik.Configuration:
    return qpik.Configuration(panda)


def test_custom_task_steps_and_solve_converges_on_it_alone(config: qpik.Configuration) -> None:
    start = config.frame_pose("ee")[2, 3]
    reach = HandHeight("ee", start - 0.2)
    posture = qpik.PostureTask(config.model, cost=1e-3)
    result = qpik.step(config, [reach, posture], dt=0.01)
    assert result.task_errors[0][0] == pytest.approx(-0.2)
    sol = qpik.solve(config, [reach, posture], dt=0.01, tol=1e-6, max_iters=200)
    assert sol.converged, "solve judges convergence by the custom task's goal_error"
    assert config.frame_pose("ee")[2, 3] == pytest.approx(start - 0.2, abs=1e-6)
    assert sol.error_history[-1, 0] <= 1e-6


def test_custom_limit_binds_and_is_named_in_the_report(config: qpik.Configuration) -> None:
    start = config.frame_pose("ee")[2, 3]
    plane = AbovePlane(config.model, "ee", start - 0.05)
    reach = HandHeight("ee", start - 0.2)
    posture = qpik.PostureTask(config.model, cost=1e-3)
    lowest = start
    for _ in range(40):
        result = qpik.step(config, [reach, posture], dt=0.01, limits=[plane])
        config.integrate(result.dq)
        lowest = min(lowest, config.frame_pose("ee")[2, 3])
    assert lowest >= start - 0.05 - 1e-3, "the plane holds to first order"
    assert lowest <= start - 0.05 + 1e-3, "and the hand comes down to it"
    named = [a for a in result.active if a.limit == "above z=" + str(start - 0.05)]
    assert named and named[0].side == "inequality" and named[0].label == "ee"
    assert named[0].multiplier > 0.0
    assert str(named[0]) == f"ee inequality (above z={start - 0.05})"


def test_custom_limit_is_measured_by_its_default_violation(config: qpik.Configuration) -> None:
    z = config.frame_pose("ee")[2, 3]
    plane = AbovePlane(config.model, "ee", z - 0.01)
    down = np.linalg.pinv(config.frame_jacobian("ee")[2:3]) @ np.array([-0.03])
    report = plane.violation(config.q, down, 0.01)
    assert list(report) == [plane.name]
    assert report[plane.name] == pytest.approx(0.02, rel=1e-6)
    assert plane.violation(config.q, np.zeros(config.model.nv), 0.01)[plane.name] == 0.0


def test_custom_classes_run_from_scenario_files(tmp_path: Path) -> None:
    path = tmp_path / "custom.toml"
    path.write_text(
        'robot = "panda"\ntol = 1e-5\nsteps = 300\n'
        '[[tasks]]\ntype = "hand_height"\nsite = "ee"\nheight = 0.4\n'
        '[[tasks]]\ntype = "posture"\ncost = 1e-3\n'
        '[[limits]]\ntype = "above_plane"\nsite = "ee"\nheight = 0.45\n'
    )
    scenario = load_scenario(path)
    assert isinstance(scenario.tasks[0], HandHeight) and isinstance(scenario.limits[0], AbovePlane)
    comparison = compare(scenario, ["qp", "dls"])
    by = {row.method: row for row in comparison.rows}
    assert by["qp"].measures["above z=0.45"] <= 1e-3, "the QP keeps the plane"
    assert by["dls"].measures["above z=0.45"] > 0.04, "DLS ignores it and goes down to 0.4"
    assert any("above z=0.45" in b for b in by["qp"].binding_limits)
    assert "above z=0.45" in comparison.table()
