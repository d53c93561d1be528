"""Quaternions in x, y, z, w order: algebra, conversions and error handling, against scipy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from arm_tracking.geometry import quaternion as quat

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
raw_quaternions = arrays(np.float64, (4,), elements=finite).filter(
    lambda q: np.linalg.norm(q) > 1e-3
)
unit_quaternions = raw_quaternions.map(lambda q: q / np.linalg.norm(q))
vectors = arrays(np.float64, (3,), elements=finite)


def same_rotation(a: np.ndarray, b: np.ndarray, tol: float = 1e-12) -> bool:
    return bool(np.all(np.abs(np.abs(np.sum(a * b, axis=-1)) - 1.0) < tol))


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(unit_quaternions, unit_quaternions)
def test_multiply_matches_scipy_composition(a, b):
    expected = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    assert same_rotation(quat.multiply(a, b), expected)


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(unit_quaternions, vectors)
def test_rotate_matches_matrix_product(q, v):
    np.testing.assert_allclose(quat.rotate(q, v), quat.to_matrix(q) @ v, atol=1e-12)
    np.testing.assert_allclose(quat.rotate(q, v), Rotation.from_quat(q).apply(v), atol=1e-12)


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(unit_quaternions)
def test_matrix_round_trip_and_orthonormality(q):
    R = quat.to_matrix(q)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    back = quat.from_matrix(R)
    assert back[3] >= 0.0
    assert same_rotation(back, q)


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(unit_quaternions)
def test_conjugate_is_inverse(q):
    np.testing.assert_allclose(quat.multiply(q, quat.conjugate(q)), [0, 0, 0, 1], atol=1e-12)


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(raw_quaternions)
def test_inverse_of_non_unit_quaternion(q):
    np.testing.assert_allclose(quat.multiply(quat.inverse(q), q), [0, 0, 0, 1], atol=1e-9)


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(unit_quaternions)
def test_rotation_vector_round_trip(q):
    rv = quat.to_rotation_vector(q)
    assert np.linalg.norm(rv) <= np.pi + 1e-12
    assert same_rotation(quat.from_rotation_vector(rv), q, tol=1e-10)
    if np.linalg.norm(rv) < np.pi - 1e-6:  # at π the axis sign is a free choice
        np.testing.assert_allclose(rv, Rotation.from_quat(q).as_rotvec(), atol=1e-9)


def test_axis_angle_is_xyzw_ordered():
    q = quat.from_axis_angle([0.0, 0.0, 1.0], np.pi / 2)
    np.testing.assert_allclose(q, [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])
    np.testing.assert_allclose(quat.rotate(q, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-15)


def test_vectorised_over_samples_broadcasts_single_quaternion():
    rng = np.random.default_rng(3)
    many = Rotation.random(50, random_state=rng).as_quat()
    one = Rotation.random(random_state=rng).as_quat()
    out = quat.multiply(one, many)
    assert out.shape == (50, 4)
    for k in (0, 17, 49):
        assert same_rotation(out[k], quat.multiply(one, many[k]))


def test_angle_between_is_precise_for_tiny_angles():
    q = quat.from_axis_angle([1.0, 0.0, 0.0], 1e-9)
    assert quat.angle_between(quat.identity(), q) == pytest.approx(1e-9, rel=1e-6)
    assert quat.angle_between(q, -q) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize(
    ('bad', 'message'),
    [
        ([0.0, 0.0, 0.0, 0.0], 'zero norm'),
        ([np.nan, 0.0, 0.0, 1.0], 'NaN'),
        ([0.0, np.inf, 0.0, 1.0], 'NaN or infinite'),
    ],
)
def test_normalize_rejects_zero_and_nan_naming_the_sample(bad, message):
    samples = np.array([[0.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 1.0], bad])
    with pytest.raises(quat.QuaternionError, match=rf'orientation: {message}.*sample 2'):
        quat.normalize(samples, 'orientation')
    np.testing.assert_allclose(quat.normalize(samples[:2])[0], [0, 0, 0, 1])


def test_wrong_shape_is_rejected():
    with pytest.raises(quat.QuaternionError, match=r'shape \(\.\.\., 4\)'):
        quat.multiply(np.zeros((3, 3)), quat.identity())
