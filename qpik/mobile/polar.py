"""Polar coordinates of a planar base relative to its goal: distance, bearing, approach, heading."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from .._util.validate import finite_array


def wrap_angle(angle: float) -> float:
    r"""``angle`` [rad] wrapped into :math:`(-\pi, \pi]`."""
    wrapped = float(np.pi - np.mod(np.pi - angle, 2.0 * np.pi))
    return wrapped if wrapped > -np.pi else np.pi  # np.mod may round up to 2 pi


class PolarCoordinates(NamedTuple):
    r"""Where the goal :math:`(x_g, y_g, \theta_g)` lies from a base at :math:`(x, y, \theta)`.

    .. math::

        \rho = \|(x_g - x, y_g - y)\|, \qquad
        \alpha = \operatorname{atan2}(y_g - y, x_g - x) - \theta + k\pi \in (-\pi/2, \pi/2],

        \eta = \theta_g - \theta \in (-\pi, \pi], \qquad \beta = \eta - \alpha \in (-\pi, \pi],

    with the integer :math:`k` that brings :math:`\alpha` into :math:`(-\pi/2, \pi/2]`: the
    bearing is taken from the base's front, or from its back when the goal lies behind it
    (``direction`` -1), so that the base backs up to a goal behind it. :math:`\beta` depends on
    the position only, not on :math:`\theta`, except where the bearing crosses :math:`\pm\pi/2`
    and the direction switches: there :math:`\alpha` and :math:`\beta` jump by :math:`\pi`. It
    is computed from the position alone, as
    :math:`\beta = \theta_g - \operatorname{atan2}(y_g - y, x_g - x)` (:math:`+ \pi` backing
    up), so that a turn on the spot cannot move it across the wrap at :math:`\pm\pi` by
    rounding, where the law would switch the way round that it approaches the goal.
    At :math:`\rho = 0` the bearing is taken as :math:`\operatorname{atan2}(0, 0) = 0`.

    Attributes:
        distance: :math:`\rho` [m].
        bearing: :math:`\alpha` [rad].
        approach: :math:`\beta` [rad].
        heading_error: :math:`\eta` [rad].
        direction: +1 to drive forward to the goal, -1 to back up to it.
    """

    distance: float
    bearing: float
    approach: float
    heading_error: float
    direction: int


def polar_coordinates(pose: npt.ArrayLike, goal: npt.ArrayLike) -> PolarCoordinates:
    """Polar coordinates of ``goal`` ``[x_g, y_g, theta_g]`` seen from ``pose`` ``[x, y, theta]``
    ([m, m, rad]).

    Raises:
        InvalidShape: if either is not three numbers.
        NonFiniteValue: if either holds NaN or infinity.
    """
    x, y, theta = finite_array(pose, "pose", (3,))
    x_goal, y_goal, theta_goal = finite_array(goal, "goal", (3,))
    dx, dy = x_goal - x + 0.0, y_goal - y + 0.0  # -0.0 + 0.0 is 0.0: atan2(0, 0) = 0, never ±pi
    toward = float(np.arctan2(dy, dx))  # the goal's direction in the world
    bearing = wrap_angle(toward - theta)
    direction = 1
    if bearing > 0.5 * np.pi:  # behind: both shifts by pi are exact for |bearing| >= pi/2
        bearing, direction = bearing - np.pi, -1
    elif bearing <= -0.5 * np.pi:
        bearing, direction = bearing + np.pi, -1
    backing = np.pi if direction < 0 else 0.0
    return PolarCoordinates(
        distance=float(np.hypot(dx, dy)),
        bearing=bearing,
        approach=wrap_angle(theta_goal - toward + backing),
        heading_error=wrap_angle(theta_goal - theta),
        direction=direction,
    )
