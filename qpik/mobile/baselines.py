"""Baselines outside the QP: the classic polar controller of a unicycle, and its integration."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from .._util.validate import finite_array, positive, scalar
from ..exceptions import InvalidParameter
from .polar import polar_coordinates, wrap_angle


class UnicycleCommand(NamedTuple):
    r"""Speeds of a unicycle (a differential-drive base).

    Attributes:
        forward: :math:`v`, along the heading [m/s]; negative backs up.
        yaw_rate: :math:`\omega` [rad/s], counter-clockwise.
    """

    forward: float
    yaw_rate: float


def polar_controller(
    pose: npt.ArrayLike, goal: npt.ArrayLike, k_rho: float, k_alpha: float, k_beta: float
) -> UnicycleCommand:
    r"""The classic polar law that drives a unicycle to a goal pose.

    With :math:`\rho, \alpha, \beta` the goal's distance, bearing and approach seen from the
    base (:func:`qpik.polar.polar_coordinates`, so :math:`\beta = -\theta - \alpha` in the goal's
    frame, all angles wrapped):

    .. math::

        v = \pm k_\rho \rho, \qquad \omega = k_\alpha \alpha + k_\beta \beta,

    with :math:`+` when the goal lies ahead and :math:`-` when it lies behind, where the bearing
    is taken from the base's back so that the base backs up to it (Siegwart and Nourbakhsh,
    *Introduction to Autonomous Mobile Robots*, 2004, section 3.6). The form
    :math:`\omega = p_2 \alpha + p_3 \eta` (:math:`\eta = \alpha + \beta`) is this law with
    :math:`k_\alpha = p_2 + p_3`, :math:`k_\beta = p_3`.

    The gains are rates [1/s]. The closed loop is locally exponentially stable when
    :math:`k_\rho > 0`, :math:`k_\beta < 0` and :math:`k_\alpha > k_\rho`; other gains are
    rejected.

    Args:
        pose: ``[x, y, theta]`` of the base [m, m, rad].
        goal: ``[x_g, y_g, theta_g]`` [m, m, rad].
        k_rho: :math:`k_\rho` [1/s], > 0.
        k_alpha: :math:`k_\alpha` [1/s], > ``k_rho``.
        k_beta: :math:`k_\beta` [1/s], < 0.

    Raises:
        InvalidParameter: for gains that break the stability conditions.
        InvalidShape, NonFiniteValue: for a bad pose or goal.
    """
    k_rho, k_alpha, k_beta = check_polar_gains(k_rho, k_alpha, k_beta)
    polar = polar_coordinates(pose, goal)
    return UnicycleCommand(
        forward=polar.direction * k_rho * polar.distance,
        yaw_rate=k_alpha * polar.bearing + k_beta * polar.approach,
    )


def check_polar_gains(k_rho: float, k_alpha: float, k_beta: float) -> tuple[float, float, float]:
    """The polar law's gains [1/s] as floats, after checking k_rho > 0, k_beta < 0, k_alpha > k_rho.

    Raises:
        InvalidParameter: for gains that break these local stability conditions.
    """
    k_rho = positive(k_rho, "k_rho")
    k_alpha = scalar(k_alpha, "k_alpha")
    k_beta = scalar(k_beta, "k_beta")
    if k_beta >= 0.0:
        raise InvalidParameter(f"k_beta must be < 0 for stability, got {k_beta}")
    if k_alpha <= k_rho:
        raise InvalidParameter(
            f"k_alpha must be > k_rho for stability, got k_alpha {k_alpha} <= k_rho {k_rho}"
        )
    return k_rho, k_alpha, k_beta


def unicycle_step(pose: npt.ArrayLike, command: UnicycleCommand, dt: float) -> np.ndarray:
    r"""The pose ``[x, y, theta]`` after holding ``command`` for ``dt`` [s], integrated exactly.

    The base moves on an arc: with :math:`\delta = \omega\,dt`, it advances by the chord
    :math:`v\,dt\,\mathrm{sinc}(\delta / 2)` along :math:`\theta + \delta / 2`, then
    :math:`\theta \gets \theta + \delta` (wrapped into :math:`(-\pi, \pi]`), where
    :math:`\mathrm{sinc}(u) = \sin(u) / u`.
    """
    x, y, theta = finite_array(pose, "pose", (3,))
    forward = scalar(command.forward, "forward")
    turn = scalar(command.yaw_rate, "yaw_rate") * positive(dt, "dt")
    chord = forward * dt * float(np.sinc(turn / (2.0 * np.pi)))
    middle = theta + 0.5 * turn
    return np.array(
        [x + chord * np.cos(middle), y + chord * np.sin(middle), wrap_angle(theta + turn)]
    )
