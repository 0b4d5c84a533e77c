"""The mapping's ground from the source's foot contacts: where the robot's soles stand."""

from __future__ import annotations

from collections.abc import Iterable

import mujoco
import numpy as np

from ..exceptions import InvalidParameter
from . import quaternion
from .mapping import Mapping
from .metrics import contacts, foot_entries, geom_lowest_points
from .motion import Motion
from .quality import CONTACT_HEIGHT, CONTACT_SPEED


def contact_ground(
    model: mujoco.MjModel,
    mapping: Mapping,
    motions: Iterable[Motion],
    *,
    height: float = CONTACT_HEIGHT,
    speed: float = CONTACT_SPEED,
) -> float:
    r"""The ``ground_height`` [m] that stands the robot's soles on the floor where the source's
    feet touch it: the mapping's own plus the median, over every contact frame of every motion
    (:func:`qpik.retarget.contacts` at ``height`` and ``speed`` on the scaled motion) and foot
    (:func:`qpik.retarget.metrics.foot_entries`), of the lowest point :math:`z_s` of the robot
    foot body's geoms placed at the foot's target pose (:meth:`Mapping.targets` of the last
    stage; :func:`qpik.retarget.metrics.geom_lowest_points`):

    .. math:: g' = g + \operatorname{median} z_s

    A source whose feet come down below the robot's soles (a shorter foot tilted onto its heel
    or toe, an ankle lower above its sole than the robot's, scaled) gives :math:`g' < g`: the
    scaled motion is raised by :math:`g - g'`, as GMR's ``ground_height`` shifts it
    (:meth:`Mapping.scaled`), so the median contact frame's mapped sole lies on the floor.

    Raises:
        InvalidParameter: if a foot body has no geom or the motions have no contact frame.
    """
    feet = foot_entries(mapping)
    table = mapping.tables[-1]
    columns = [
        next(i for i, e in enumerate(table) if (e.human_body, e.robot_body) == foot)
        for foot in feet
    ]
    geoms = []
    for _, robot in feet:
        found = np.flatnonzero(model.geom_bodyid == model.body(robot).id)
        if not found.size:
            raise InvalidParameter(f"the robot's foot body {robot!r} has no geom to stand on")
        geoms.append(found)
    local = np.zeros((model.ngeom, 9))
    for g in range(model.ngeom):
        mujoco.mju_quat2Mat(local[g], model.geom_quat[g])
    data = mujoco.MjData(model)
    soles = []
    for motion in motions:
        scaled = mapping.scaled(motion)
        positions, orientations = mapping.targets(scaled, len(mapping.tables) - 1)
        touching = contacts(scaled, [human for human, _ in feet], height=height, speed=speed)
        rotations = quaternion.to_matrix(orientations)
        for k, column in enumerate(columns):
            body = geoms[k]
            for frame in np.flatnonzero(touching[:, k]):
                rotation, position = rotations[frame, column], positions[frame, column]
                data.geom_xpos[body] = position + model.geom_pos[body] @ rotation.T
                data.geom_xmat[body] = (rotation @ local[body].reshape(-1, 3, 3)).reshape(-1, 9)
                soles.append(geom_lowest_points(model, data)[body].min())
    if not soles:
        raise InvalidParameter("the motions have no foot contact frame to find the ground from")
    return mapping.ground_height + float(np.median(soles))
