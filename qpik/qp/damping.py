"""AdaptiveDamping: raise the DLS damping as the task Jacobian nears a singularity."""

from __future__ import annotations

import numpy as np

from .._util.validate import positive
from ..exceptions import InvalidParameter


class AdaptiveDamping:
    r"""Variable damping from the smallest singular value of the stacked task Jacobian.

    The singular-value law of Chiaverini (1997, "Singularity-robust task-priority redundancy
    resolution for real-time kinematic control of robot manipulators", IEEE T-RA 13(3)), with a
    floor :math:`\lambda_{min}` that keeps the QP strictly convex:

    .. math::

        \lambda^2 = \lambda_{min}^2 + \begin{cases}
            0 & \sigma_{min} \ge \epsilon \\
            \left(1 - (\sigma_{min}/\epsilon)^2\right) \lambda_{max}^2 & \sigma_{min} < \epsilon
        \end{cases}

    :math:`\lambda` is continuous in :math:`\sigma_{min}` and grows smoothly from
    :math:`\lambda_{min}` to :math:`\sqrt{\lambda_{min}^2 + \lambda_{max}^2}` at the singularity.
    :math:`\sigma_{min}` is the smallest of the :math:`\min(k, n_v)` singular values of the
    weighted Jacobian rows of the goal tasks (regularizers such as a posture task left out,
    as they would hide the singularity).

    Args:
        threshold: :math:`\epsilon > 0`, where damping starts to grow.
        max_damping: :math:`\lambda_{max} > 0`.
        min_damping: :math:`\lambda_{min} \ge 0`.

    The three may be set on a live object; each setting is checked as in the constructor.
    """

    __slots__ = ("_max_damping", "_min_damping", "_threshold")

    def __init__(
        self, threshold: float = 0.05, max_damping: float = 0.1, min_damping: float = 1e-3
    ) -> None:
        self.threshold = threshold
        self.max_damping = max_damping
        self.min_damping = min_damping

    @property
    def threshold(self) -> float:
        r""":math:`\epsilon > 0`, where damping starts to grow."""
        return self._threshold

    @threshold.setter
    def threshold(self, value: float) -> None:
        self._threshold = positive(value, "threshold")

    @property
    def max_damping(self) -> float:
        r""":math:`\lambda_{max} > 0`."""
        return self._max_damping

    @max_damping.setter
    def max_damping(self, value: float) -> None:
        self._max_damping = positive(value, "max_damping")

    @property
    def min_damping(self) -> float:
        r""":math:`\lambda_{min} \ge 0`."""
        return self._min_damping

    @min_damping.setter
    def min_damping(self, value: float) -> None:
        self._min_damping = positive(value, "min_damping", allow_zero=True)

    def __call__(self, jacobian: np.ndarray) -> float:
        """Damping :math:`\\lambda` for the goal tasks' weighted Jacobian ``(k, nv)``."""
        sigma = smallest_singular_value(jacobian)
        # The ratio is formed only below the threshold, where it is < 1: no overflow for a tiny one.
        ramp = 1.0 - (sigma / self.threshold) ** 2 if sigma < self.threshold else 0.0
        return float(np.sqrt(self.min_damping**2 + ramp * self.max_damping**2))

    def __repr__(self) -> str:
        return (
            f"AdaptiveDamping(threshold={self.threshold}, max_damping={self.max_damping}, "
            f"min_damping={self.min_damping})"
        )


def smallest_singular_value(jacobian: np.ndarray) -> float:
    """The smallest of the ``min(m, nv)`` singular values of a ``(m, nv)`` matrix (0 if empty)."""
    if jacobian.size == 0:
        return 0.0
    return float(np.linalg.svd(jacobian, compute_uv=False)[-1])


def resolve_damping(damping: object) -> float | AdaptiveDamping:
    """Check a ``damping`` argument: a number >= 0, "adaptive", or an :class:`AdaptiveDamping`."""
    if isinstance(damping, AdaptiveDamping):
        return damping
    if isinstance(damping, str):
        if damping == "adaptive":
            return AdaptiveDamping()
        raise InvalidParameter(
            f"damping must be a number >= 0, 'adaptive' or an AdaptiveDamping, got {damping!r}"
        )
    return positive(damping, "damping", allow_zero=True)  # type: ignore[arg-type]
