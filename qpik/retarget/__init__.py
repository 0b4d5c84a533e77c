"""Motion retargeting: human motions (DeepMimic clips, BVH, keypoint arrays) onto robots."""

from .deepmimic import deepmimic_clips as deepmimic_clips
from .ground import contact_ground as contact_ground
from .mapping import Entry as Entry
from .mapping import Mapping as Mapping
from .mapping import bundled_mappings as bundled_mappings
from .mapping import load_mapping as load_mapping
from .metrics import contacts as contacts
from .metrics import metrics as metrics
from .motion import Motion as Motion
from .quality import Metrics as Metrics
from .retargeter import Retargeter as Retargeter
from .robot_motion import RobotMotion as RobotMotion
from .sources import load_motion as load_motion
