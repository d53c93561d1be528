"""SE(3): homogeneous transforms (q_a = R_ab q_b + p_ab), inverse, adjoint."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from arm_tracking.geometry import se3, twist

finite = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)
vectors = arrays(np.float64, (3,), elements=finite)
rotations = st.integers(0, 2**32 - 1).map(lambda s: Rotation.random(random_state=s).as_matrix())


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(rotations, vectors, vectors)
def test_apply_maps_frame_b_coordinates_to_frame_a(R, p, q_b):
    g = se3.transform(R, p)
    np.testing.assert_allclose(se3.apply(g, q_b), R @ q_b + p, atol=1e-12)
    np.testing.assert_allclose((g @ np.append(q_b, 1.0))[:3], R @ q_b + p, atol=1e-12)


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(rotations, vectors)
def test_inverse_is_the_matrix_inverse(R, p):
    g = se3.transform(R, p)
    np.testing.assert_allclose(se3.inverse(g) @ g, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(se3.inverse(g), np.linalg.inv(g), atol=1e-10)


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(rotations, vectors, arrays(np.float64, (6,), elements=finite))
def test_adjoint_transforms_twists_like_conjugation(R, p, xi):
    g = se3.transform(R, p)
    expected = twist.twist_from_matrix(g @ twist.twist_matrix(xi) @ se3.inverse(g))
    np.testing.assert_allclose(se3.adjoint(g) @ xi, expected, atol=1e-10)


@settings(deadline=None)  # shared, loaded machine: no per-example timing
@given(rotations, vectors, rotations, vectors)
def test_composition_and_adjoint_homomorphism(R1, p1, R2, p2):
    g1 = se3.transform(R1, p1)
    g2 = se3.transform(R2, p2)
    np.testing.assert_allclose(se3.adjoint(g1 @ g2), se3.adjoint(g1) @ se3.adjoint(g2), atol=1e-9)
    np.testing.assert_allclose(se3.rotation(g1 @ g2), R1 @ R2, atol=1e-12)
    np.testing.assert_allclose(se3.translation(g1 @ g2), R1 @ p2 + p1, atol=1e-12)
