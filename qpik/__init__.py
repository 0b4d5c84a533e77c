"""qpik: differential inverse kinematics on MuJoCo, as damped least squares in a QP."""

from ._util import environment as _environment  # noqa: F401  (first: imports MuJoCo despite a bad MUJOCO_GL)

# isort: split
from . import compiled as compiled
from .configuration import Configuration as Configuration
from .exceptions import CompiledCoreUnavailable as CompiledCoreUnavailable
from .exceptions import IgnoredEnvironment as IgnoredEnvironment
from .exceptions import InvalidConfiguration as InvalidConfiguration
from .exceptions import InvalidFrame as InvalidFrame
from .exceptions import InvalidJoint as InvalidJoint
from .exceptions import InvalidOutput as InvalidOutput
from .exceptions import InvalidParameter as InvalidParameter
from .exceptions import InvalidShape as InvalidShape
from .exceptions import InvalidTarget as InvalidTarget
from .exceptions import MissingDependency as MissingDependency
from .exceptions import MissingLimits as MissingLimits
from .exceptions import NonFiniteValue as NonFiniteValue
from .exceptions import NoSolutionFound as NoSolutionFound
from .exceptions import OutsideJointRange as OutsideJointRange
from .exceptions import QpikError as QpikError
from .exceptions import QpikWarning as QpikWarning
from .exceptions import RenderingUnavailable as RenderingUnavailable
from .exceptions import ScenarioError as ScenarioError
from .exceptions import UnknownKeyframe as UnknownKeyframe
from .exceptions import UnknownRobot as UnknownRobot
from .experiments.compare import Comparison as Comparison
from .experiments.compare import RunSummary as RunSummary
from .experiments.compare import compare as compare
from .limits.acceleration import AccelerationLimit as AccelerationLimit
from .limits.collision_avoidance import CollisionAvoidanceLimit as CollisionAvoidanceLimit
from .limits.com_polygon import ComPolygonLimit as ComPolygonLimit
from .limits.cone import ConeLimit as ConeLimit
from .limits.diff_drive import BaseVelocity as BaseVelocity
from .limits.diff_drive import DiffDriveBase as DiffDriveBase
from .limits.diff_drive import WheelSpeeds as WheelSpeeds
from .limits.equality_constraint import EqualityConstraintLimit as EqualityConstraintLimit
from .limits.joint_position import JointPositionLimit as JointPositionLimit
from .limits.joint_velocity import JointVelocityLimit as JointVelocityLimit
from .limits.limit import Bounds as Bounds
from .limits.limit import Equality as Equality
from .limits.limit import Inequality as Inequality
from .limits.limit import Limit as Limit
from .mobile import baselines as baselines
from .mobile.polar import PolarCoordinates as PolarCoordinates
from .mobile.polar import polar_coordinates as polar_coordinates
from .qp.damping import AdaptiveDamping as AdaptiveDamping
from .qp.methods import METHODS as METHODS
from .qp.problem import Problem as Problem
from .render import render as render
from .render import save_video as save_video
from .robots import bundled_robots as bundled_robots
from .robots import load_robot as load_robot
from .se3 import pose as pose
from .solve import SolveResult as SolveResult
from .solve import solve as solve
from .step import ActiveLimit as ActiveLimit
from .step import StepResult as StepResult
from .step import step as step
from .stepper import Stepper as Stepper
from .tasks.axis_align import AxisAlignTask as AxisAlignTask
from .tasks.base_heading import BaseHeadingTask as BaseHeadingTask
from .tasks.com import ComTask as ComTask
from .tasks.damping import DampingTask as DampingTask
from .tasks.kinetic_energy import KineticEnergyTask as KineticEnergyTask
from .tasks.look_at import LookAtTask as LookAtTask
from .tasks.low_acceleration import LowAccelerationTask as LowAccelerationTask
from .tasks.pose import PoseTask as PoseTask
from .tasks.posture import PostureTask as PostureTask
from .tasks.relative_pose import RelativePoseTask as RelativePoseTask
from .tasks.task import Residual as Residual
from .tasks.task import Task as Task

__version__ = "0.1.0"
