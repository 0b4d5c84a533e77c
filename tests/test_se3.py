"""SO(3) helpers: log map, orientation error, inverse right Jacobian, target validation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import qpik
from qpik import se3

vectors = arrays(float, 3, elements=st.floats(-3.0, 3.0))


def exp_rotation(phi: np.ndarray) -> np.ndarray:
    """Rodrigues' formula, written out here independently of the code under test."""
    theta = np.linalg.norm(phi)
    hat = se3.skew(phi)
    if theta < 1e-12:
        return np.eye(3) + hat
    return np.eye(3) + np.sin(theta) / theta * hat + (1 - np.cos(theta)) / theta**2 * hat @ hat


@given(vectors)
def test_log_inverts_exp_inside_the_principal_range(phi: np.ndarray) -> None:
    assume(np.linalg.norm(phi) < np.pi - 1e-6)
    np.testing.assert_allclose(se3.log_rotation(exp_rotation(phi)), phi, atol=1e-9)


@given(vectors, vectors)
def test_orientation_error_is_the_rotation_from_current_to_target(
    a: np.ndarray, b: np.ndarray
) -> None:
    target, current = exp_rotation(a), exp_rotation(b)
    error = se3.orientation_error(target, current)
    np.testing.assert_allclose(exp_rotation(error) @ current, target, atol=1e-9)
    assert np.linalg.norm(error) <= np.pi + 1e-9


@given(vectors, arrays(float, 3, elements=st.floats(-1.0, 1.0)))
def test_right_jacobian_inverse_matches_finite_differences(phi: np.ndarray, x: np.ndarray) -> None:
    assume(np.linalg.norm(phi) < 3.0)
    eps = 1e-6
    plus = se3.log_rotation(exp_rotation(phi) @ exp_rotation(eps * x))
    minus = se3.log_rotation(exp_rotation(phi) @ exp_rotation(-eps * x))
    np.testing.assert_allclose(
        se3.right_jacobian_inverse(phi) @ x, (plus - minus) / (2 * eps), atol=1e-6
    )


def test_right_jacobian_inverse_is_continuous_where_the_series_takes_over() -> None:
    below = se3.right_jacobian_inverse(np.array([0.0, 0.0, 0.9999e-4]))
    above = se3.right_jacobian_inverse(np.array([0.0, 0.0, 1.0001e-4]))
    np.testing.assert_allclose(below, above, atol=1e-8)
    np.testing.assert_array_equal(se3.right_jacobian_inverse(np.zeros(3)), np.eye(3))
    assert np.all(np.isfinite(se3.right_jacobian_inverse(np.array([np.pi, 0.0, 0.0]))))


def test_quaternion_to_rotation_matches_mujoco() -> None:
    quat = np.array([0.3, -0.2, 0.9, 0.1])
    expected = np.empty(9)
    mujoco.mju_quat2Mat(expected, quat / np.linalg.norm(quat))
    np.testing.assert_allclose(se3.quaternion_to_rotation(quat), expected.reshape(3, 3))
    with pytest.raises(qpik.InvalidTarget, match="non-zero"):
        se3.quaternion_to_rotation([0, 0, 0, 0])


@pytest.mark.parametrize(
    ("matrix", "error"),
    [
        (np.eye(3), qpik.InvalidShape),
        (np.diag([1.0, 1.0, 1.0, 2.0]), qpik.InvalidTarget),
        (np.diag([1.0, 1.0, -1.0, 1.0]), qpik.InvalidTarget),
        (np.diag([1.0, 2.0, 1.0, 1.0]), qpik.InvalidTarget),
        (np.full((4, 4), np.nan), qpik.NonFiniteValue),
        ("not a matrix", qpik.InvalidShape),
    ],
)
def test_invalid_transforms_are_rejected(matrix: object, error: type) -> None:
    with pytest.raises(error):
        se3.transform(matrix)  # type: ignore[arg-type]
