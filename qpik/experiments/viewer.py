"""``qpik view``: a scenario run live in MuJoCo's viewer, its first pose task's target dragged
with the mouse (teleoperation).

The target is a mocap body added to a copy of the robot's model (:func:`model_with_target`);
each tick of :class:`Teleoperation` sets the pose task's target to that body's pose, takes one
step and integrates it. In the viewer, double-click the orange target, then drag it with
Ctrl + right mouse button (move) or Ctrl + left mouse button (turn).
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from collections.abc import Callable

import mujoco
import numpy as np
import numpy.typing as npt

from ..configuration import Configuration
from ..exceptions import InvalidParameter, RenderingUnavailable
from ..robots import robot_spec
from ..se3 import pose, transform
from ..step import StepResult, step
from ..tasks.pose import PoseTask
from .scenario import Scenario

TARGET_BODY = "qpik_target"
"""Name of the mocap body that carries the target."""


def model_with_target(
    robot: str | os.PathLike[str], transform_target_to_world: npt.ArrayLike, size: float = 0.05
) -> mujoco.MjModel:
    """The robot's model with a mocap body named ``qpik_target`` added at a pose.

    The body has no joint, so ``nq``, ``nv`` and every joint, frame and keyframe of the robot
    are unchanged; it carries a sphere and its x, y, z axes (red, green, blue) that collide
    with nothing.

    Args:
        robot: A bundled robot's name or a robot file, as for :func:`qpik.load_robot`.
        transform_target_to_world: The body's pose, a 4x4 transform.
        size: Length of the drawn axes [m].
    """
    target = transform(transform_target_to_world, "target")
    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, target[:3, :3].flatten())
    spec = robot_spec(robot)
    body = spec.worldbody.add_body(name=TARGET_BODY, mocap=True, pos=target[:3, 3], quat=quaternion)
    visual = {"contype": 0, "conaffinity": 0, "density": 0.0}
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[size / 4, 0, 0], rgba=[1, 0.55, 0, 0.6], **visual
    )
    for axis in range(3):
        tip = np.zeros(3)
        tip[axis] = size
        color = [0.15, 0.15, 0.15, 1.0]
        color[axis] = 0.9
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, *tip],
            size=[size / 14, 0, 0],
            rgba=color,
            **visual,
        )
    return spec.compile()


class Teleoperation:
    """A scenario's tasks and limits stepped toward a target that someone moves.

    The target is the mocap body of :func:`model_with_target`, placed at the scenario's first
    pose task's target; :meth:`tick` makes that task follow the body (it changes the task's
    target in place).

    Args:
        scenario: The scenario: its robot, start, tasks, limits, dt, damping, method, solver.

    Attributes:
        model: The robot's model with the target body.
        config: The configuration being stepped; ``config.data`` is what a viewer shows.
        task: The pose task that follows the target.
    """

    def __init__(self, scenario: Scenario) -> None:
        task = next((t for t in scenario.tasks if isinstance(t, PoseTask)), None)
        if task is None or task.transform_target_to_world is None:
            raise InvalidParameter("teleoperation needs a pose task with a target to follow")
        self.scenario = scenario
        self.task = task
        self.model = model_with_target(scenario.robot, task.transform_target_to_world)
        self.config = Configuration(self.model, scenario.start)
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, TARGET_BODY)
        self._mocap = int(self.model.body_mocapid[body])

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data of :attr:`config`, with the target body's pose in ``mocap_pos`` and
        ``mocap_quat``."""
        return self.config.data

    def move_target(self, transform_target_to_world: npt.ArrayLike) -> None:
        """Put the target body at a pose (what dragging it in the viewer does)."""
        target = transform(transform_target_to_world, "target")
        self.data.mocap_pos[self._mocap] = target[:3, 3]
        mujoco.mju_mat2Quat(self.data.mocap_quat[self._mocap], target[:3, :3].flatten())

    def tick(self) -> StepResult:
        """Set the task's target to the target body's pose, take one step and integrate it."""
        data = self.data
        self.task.set_target(pose(data.mocap_pos[self._mocap], data.mocap_quat[self._mocap]))
        scenario = self.scenario
        result = step(
            self.config,
            scenario.tasks,
            scenario.dt,
            scenario.limits,
            damping=scenario.damping,
            method=scenario.method,
            solver=scenario.solver,
            gamma=scenario.gamma,
        )
        self.config.integrate(result.dq)
        return result


def check_display() -> None:
    """Check that a window can be opened here.

    Raises:
        RenderingUnavailable: if there is no display (``DISPLAY`` and ``WAYLAND_DISPLAY``
            unset on Linux) or GLFW cannot start.
    """
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise RenderingUnavailable(
            "the viewer needs a display, and DISPLAY is not set: run it on a desktop or with X "
            "forwarding; without one, write a video with `qpik run SCENARIO --render OUT.gif` "
            "and MUJOCO_GL=egl"
        )
    import glfw

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        started = glfw.init()
    if not started:
        reason = "; ".join(str(warning.message) for warning in caught) or "no reason given"
        raise RenderingUnavailable(
            f"the viewer needs a display, and GLFW could not open one: {reason}; check DISPLAY"
        )


def view(scenario: Scenario, until: Callable[[Teleoperation], bool] | None = None) -> None:
    """Run ``scenario`` live in MuJoCo's passive viewer, the first pose task following the
    target body, in real time (one step per ``dt``), until the window is closed.

    Args:
        scenario: The scenario to run.
        until: Optional: stop as well once this returns true (it is called before each tick).

    Raises:
        RenderingUnavailable: if there is no display.
    """
    check_display()
    import mujoco.viewer

    teleoperation = Teleoperation(scenario)
    with mujoco.viewer.launch_passive(teleoperation.model, teleoperation.data) as handle:
        while handle.is_running() and not (until and until(teleoperation)):
            started = time.perf_counter()
            with handle.lock():
                teleoperation.tick()
            handle.sync()
            time.sleep(max(0.0, scenario.dt - (time.perf_counter() - started)))
