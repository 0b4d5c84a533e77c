"""MuJoCo's import, made safe from a bad ``MUJOCO_GL``: imported first by ``qpik/__init__.py``.

MuJoCo refuses to import at all when ``MUJOCO_GL`` names no OpenGL backend it knows, though
inverse kinematics draws nothing. qpik then drops the variable and warns
(:class:`qpik.exceptions.IgnoredEnvironment`); rendering picks its backend as if it were unset,
and says so (:class:`qpik.exceptions.RenderingUnavailable`) if none works.
"""

from __future__ import annotations

import os
import warnings

from ..exceptions import IgnoredEnvironment

try:
    import mujoco as mujoco
except RuntimeError as error:
    if "MUJOCO_GL" not in str(error):
        raise
    value = os.environ.pop("MUJOCO_GL")
    warnings.warn(
        f"MUJOCO_GL={value!r} names no OpenGL backend MuJoCo knows, so qpik ignores it; to "
        "render, set it to one MuJoCo takes (on Linux: egl, osmesa or glfw) or unset it",
        IgnoredEnvironment,
        stacklevel=2,
    )
    import mujoco as mujoco
