"""Types of qpik's compiled core (src/module.cpp); qpik/compiled.py is its only caller."""

from collections.abc import Callable
from typing import Any

import numpy as np

MUJOCO_HEADER_VERSION: int
NON_FINITE: int

def mujoco_library_version() -> int: ...
def integrate(model: int, data: int, dq: np.ndarray) -> bool: ...
def pose_target(value: np.ndarray, quaternion: np.ndarray) -> bool: ...

class Layout:
    nv: int
    errors: int
    rows: int
    equalities: int
    inequalities: int
    bounded: int
    dq: int
    error: int
    damping: int
    exitflag: int
    lower: int
    upper: int
    jacobian: int
    target: int
    eq_matrix: int
    eq_vector: int
    in_matrix: int
    in_vector: int
    multipliers: int
    own_bounds: int
    in_count: int
    in_labels: int
    size: int

class Plan:
    def __init__(self, model: int, data: int) -> None: ...
    def add_pose(
        self, kind: int, id: int, cost: np.ndarray, gain: float, has_orientation: bool
    ) -> None: ...
    def add_posture(self, cost: np.ndarray, gain: float, rotations: np.ndarray) -> None: ...
    def add_com(self, cost: np.ndarray, gain: float) -> None: ...
    def add_damping(self, cost: np.ndarray) -> None: ...
    def add_relative_pose(
        self,
        kind: int,
        id: int,
        root_kind: int,
        root_id: int,
        cost: np.ndarray,
        gain: float,
        has_orientation: bool,
    ) -> None: ...
    def add_base_heading(
        self,
        dofs: np.ndarray,
        qpos: np.ndarray,
        cost: float,
        bearing_gain: float,
        heading_gain: float,
        blend_radius: float,
    ) -> None: ...
    def add_joint_position(
        self,
        qpos: np.ndarray,
        dofs: np.ndarray,
        low: np.ndarray,
        high: np.ndarray,
        gain: float,
        ball_qpos: np.ndarray,
        ball_dofs: np.ndarray,
        ball_max: np.ndarray,
        ball_tilt: np.ndarray,
        ball_band: np.ndarray,
        margin: float,
        slide: float,
        axis_angle: float,
    ) -> None: ...
    def add_joint_velocity(self, dofs: np.ndarray, max_velocity: np.ndarray) -> None: ...
    def add_equality_constraint(self, equations: np.ndarray, gain: float) -> None: ...
    def add_collision_avoidance(
        self,
        geoms: np.ndarray,
        bounded: np.ndarray,
        radii: np.ndarray,
        planes: np.ndarray,
        counts: np.ndarray,
        points: np.ndarray,
        point_radii: np.ndarray,
        minimum_distance: float,
        detection_distance: float,
        gain: float,
        max_step: float,
    ) -> None: ...
    def add_diff_drive(
        self,
        dofs: np.ndarray,
        yaw_qpos: int,
        wheel_radius: float,
        track_width: float,
        max_wheel_speed: float,
    ) -> None: ...
    def set_levels(self, levels: np.ndarray) -> None: ...
    def task_rows(self) -> list[int]: ...
    def finish(self) -> Layout: ...
    def set_pose_target(self, index: int, target: np.ndarray, quaternion: np.ndarray) -> None: ...
    def set_relative_pose_target(
        self, index: int, target: np.ndarray, quaternion: np.ndarray
    ) -> None: ...
    def set_com_target(self, index: int, xyz: np.ndarray) -> None: ...
    def set_posture_target(self, index: int, q: np.ndarray) -> None: ...
    def set_heading_goal(self, index: int, goal: np.ndarray, heading_only: bool) -> None: ...
    def daqp_heap_allocations(self) -> int: ...
    def step(self, dt: float, damping: float, adaptive: np.ndarray | None) -> np.ndarray: ...
    def solve(
        self,
        frame_tasks: np.ndarray,
        heading_tasks: np.ndarray,
        position_tol: float,
        orientation_tol: float,
        restart_qpos: np.ndarray,
        restart_low: np.ndarray,
        restart_high: np.ndarray,
        restarts: int,
        dt: float,
        damping: float,
        adaptive: np.ndarray | None,
        max_iters: int,
        deadline: float,
        draw: Callable[[int], np.ndarray],
        retry: Callable[[np.ndarray], bool],
    ) -> dict[str, Any]: ...
