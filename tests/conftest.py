"""Fixtures of the test suite; the shared helpers are in helpers.py."""

from __future__ import annotations

import ctypes.util
import os

if "MUJOCO_GL" not in os.environ and ctypes.util.find_library("EGL"):
    # Offscreen rendering (tests/test_render.py) without a display; read when mujoco is imported.
    os.environ["MUJOCO_GL"] = "egl"

import mujoco
import pytest
from helpers import ROBOTS
from hypothesis import settings

import qpik

# The suite is deterministic: hypothesis draws the same examples on every run and machine.
settings.register_profile("deterministic", derandomize=True, database=None)
settings.load_profile("deterministic")


@pytest.fixture(autouse=True)
def elsewhere(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test runs from an empty folder of its own, so a path taken relative to the working
    directory fails in every run, not only when someone runs pytest from another folder."""
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))


@pytest.fixture(params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture
def panda() -> mujoco.MjModel:
    return qpik.load_robot("panda")


@pytest.fixture
def ur5e() -> mujoco.MjModel:
    return qpik.load_robot("ur5e")
