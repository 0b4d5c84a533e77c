"""qpik: differential inverse kinematics on MuJoCo, as damped least squares in a QP."""

from . import baselines as baselines
from . import compiled as compiled
from .compare import Comparison as Comparison
from .compare import RunSummary as RunSummary
from .compare import compare as compare
from .configuration import Configuration as Configuration
from .damping import AdaptiveDamping as AdaptiveDamping
from .exceptions import CompiledCoreUnavailable as CompiledCoreUnavailable
from .exceptions import InvalidFrame as InvalidFrame
from .exceptions import InvalidJoint as InvalidJoint
from .exceptions import InvalidParameter as InvalidParameter
from .exceptions import InvalidShape as InvalidShape
from .exceptions import InvalidTarget as InvalidTarget
from .exceptions import MissingLimits as MissingLimits
from .exceptions import NonFiniteValue as NonFiniteValue
from .exceptions import NoSolutionFound as NoSolutionFound
from .exceptions import QpikError as QpikError
from .exceptions import ScenarioError as ScenarioError
from .exceptions import UnknownRobot as UnknownRobot
from .limits.diff_drive import BaseVelocity as BaseVelocity
from .limits.diff_drive import DiffDriveBase as DiffDriveBase
from .limits.diff_drive import WheelSpeeds as WheelSpeeds
from .limits.joint_position import JointPositionLimit as JointPositionLimit
from .limits.joint_velocity import JointVelocityLimit as JointVelocityLimit
from .limits.limit import Bounds as Bounds
from .limits.limit import Equality as Equality
from .limits.limit import Inequality as Inequality
from .limits.limit import Limit as Limit
from .polar import PolarCoordinates as PolarCoordinates
from .polar import polar_coordinates as polar_coordinates
from .problem import Problem as Problem
from .robots import bundled_robots as bundled_robots
from .robots import load_robot as load_robot
from .step import ActiveLimit as ActiveLimit
from .step import SolveResult as SolveResult
from .step import StepResult as StepResult
from .step import solve as solve
from .step import step as step
from .tasks.base_heading import BaseHeadingTask as BaseHeadingTask
from .tasks.pose import PoseTask as PoseTask
from .tasks.posture import PostureTask as PostureTask
from .tasks.task import Residual as Residual
from .tasks.task import Task as Task

__version__ = "0.1.0"
