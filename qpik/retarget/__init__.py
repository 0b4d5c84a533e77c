"""Motion retargeting: human motions (DeepMimic clips, BVH, keypoint arrays) onto robots."""

from .deepmimic import deepmimic_clips as deepmimic_clips
from .motion import Motion as Motion
from .sources import load_motion as load_motion
