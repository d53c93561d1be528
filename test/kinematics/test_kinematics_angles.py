"""Joint angle decomposition: round trips, gimbal behaviour, the 2-DoF projection, mirroring."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from arm_tracking.geometry import quaternion as quat
from arm_tracking.kinematics import (
    JOINT_NAMES,
    SEGMENTS,
    ArmModel,
    joint_angles,
    joint_positions,
    segment_orientations_from_angles,
)
from arm_tracking.kinematics.angles import GIMBAL_COS

RIGHT = ArmModel()
LEFT = ArmModel(side='left')
# Ranges away from the decomposition singularities (middle angles ±90°) and the ±π wrap.
LOW = np.array([-2.8, -1.4, -2.8, -2.8, -2.8, -1.4, -1.4])
HIGH = -LOW


def random_angles(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(LOW, HIGH, (n, 7))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([RIGHT, LEFT]))
def test_random_angles_round_trip(seed, model):
    theta = random_angles(seed, 64)
    orientations = segment_orientations_from_angles(model, theta)
    np.testing.assert_allclose(joint_angles(model, orientations), theta, atol=1e-9)
    direct = joint_positions(model, orientations, 'direct')
    constrained = joint_positions(model, orientations, 'constrained')
    for key in direct:
        np.testing.assert_allclose(constrained[key], direct[key], atol=1e-12)


def test_single_sample_shapes():
    theta = random_angles(1, 1)[0]
    orientations = segment_orientations_from_angles(RIGHT, theta)
    assert orientations['hand'].shape == (4,)
    assert joint_angles(RIGHT, orientations).shape == (7,)
    assert joint_positions(RIGHT, orientations)['wrist'].shape == (3,)


@pytest.mark.parametrize('abduction', [np.pi / 2, -np.pi / 2])
def test_exact_gimbal_puts_the_rotation_into_flexion(abduction):
    theta = np.zeros((1, 7))
    theta[0, :3] = [0.4, abduction, 0.3]  # only flexion ± rotation is defined here
    q = segment_orientations_from_angles(RIGHT, theta)
    got = joint_angles(RIGHT, q)
    assert got[0, 2] == 0.0
    assert got[0, 1] == pytest.approx(abduction, abs=1e-12)
    back = segment_orientations_from_angles(RIGHT, got)
    for s in SEGMENTS:
        assert quat.angle_between(back[s], q[s])[0] < 1e-12


@pytest.mark.parametrize('offset', [1e-12, 1e-9, 1e-8, 2e-8, 1e-7, 1e-5])
def test_near_gimbal_angles_reproduce_the_orientation(offset):
    theta = np.array([[0.7, np.pi / 2 - offset, -0.5, 0.1, 0.2, 0.1, 0.1]])
    q = segment_orientations_from_angles(RIGHT, theta)
    got = joint_angles(RIGHT, q)
    back = segment_orientations_from_angles(RIGHT, got)
    for s in SEGMENTS:
        assert quat.angle_between(back[s], q[s])[0] < 1e-7
    if offset > 10 * GIMBAL_COS:  # outside the switch, the ordinary decomposition is exact
        np.testing.assert_allclose(got, theta, atol=1e-6)


def test_constrained_mode_drops_elbow_varus_and_wrist_twist():
    theta = np.array([0.2, -0.3, 0.4, 1.0, 0.5, 0.3, -0.2])
    axes, dropped = RIGHT.joint_axes, RIGHT.dropped_axes

    def rot(axis: np.ndarray, angle: float) -> np.ndarray:
        return quat.from_axis_angle(axis, angle)

    upper = segment_orientations_from_angles(RIGHT, theta)['upper_arm']
    # Elbow exp(ω̂₄θ₄) exp(ω̂ₘ·0.1) exp(ω̂₅θ₅) with a carrying angle the model cannot perform,
    # wrist exp(ω̂₆θ₆) exp(ω̂₇θ₇) exp(ω̂ₜ·0.2) with a twist about the hand's long axis.
    elbow = quat.multiply(
        quat.multiply(rot(axes[3], theta[3]), rot(dropped[0], 0.1)), rot(axes[4], theta[4])
    )
    wrist = quat.multiply(
        quat.multiply(rot(axes[5], theta[5]), rot(axes[6], theta[6])), rot(dropped[1], 0.2)
    )
    fore = quat.multiply(upper, elbow)
    measured = {'upper_arm': upper, 'forearm': fore, 'hand': quat.multiply(fore, wrist)}
    np.testing.assert_allclose(joint_angles(RIGHT, measured), theta, atol=1e-12)
    # The direct mode follows the carrying angle, the constrained mode projects it away.
    constrained = joint_positions(RIGHT, measured, 'constrained')
    direct = joint_positions(RIGHT, measured, 'direct')
    ideal = joint_positions(RIGHT, segment_orientations_from_angles(RIGHT, theta))
    assert np.linalg.norm(direct['wrist'] - ideal['wrist']) > 0.01
    for key in ideal:
        np.testing.assert_allclose(constrained[key], ideal[key], atol=1e-12)


def mirror(q: np.ndarray) -> np.ndarray:
    """The quaternion of M R M, M = diag(1, −1, 1) (reflection through the sagittal plane)."""
    return q * np.array([-1.0, 1.0, -1.0, 1.0])


def test_left_arm_mirrors_the_right_arm():
    theta = random_angles(7, 100)
    right = segment_orientations_from_angles(RIGHT, theta)
    left = segment_orientations_from_angles(LEFT, theta)
    for s in SEGMENTS:
        assert np.max(quat.angle_between(left[s], mirror(right[s]))) < 1e-12
    np.testing.assert_allclose(
        joint_angles(LEFT, {s: mirror(q) for s, q in right.items()}), theta, atol=1e-9
    )
    pr = joint_positions(RIGHT, right)
    pl = joint_positions(LEFT, left, 'constrained')
    for key in pr:
        np.testing.assert_allclose(pl[key], pr[key] * [1.0, -1.0, 1.0], atol=1e-12)


def test_left_abduction_moves_the_arm_to_the_left():
    theta = np.zeros(7)
    theta[JOINT_NAMES.index('shoulder_abduction')] = np.pi / 2
    p = joint_positions(LEFT, segment_orientations_from_angles(LEFT, theta))
    np.testing.assert_allclose(p['elbow'], [0, LEFT.upper_arm_length_m, 0], atol=1e-15)


def test_invalid_samples_give_nan_and_keep_the_rest():
    q = segment_orientations_from_angles(RIGHT, random_angles(3, 5))
    q['forearm'] = q['forearm'].copy()
    q['forearm'][2] = 0.0
    q['hand'] = q['hand'].copy()
    q['hand'][4, 1] = np.nan
    angles = joint_angles(RIGHT, q)
    assert np.all(np.isnan(angles[2, 3:]))
    assert np.all(np.isfinite(angles[[0, 1, 3]]))
    p = joint_positions(RIGHT, q)
    assert np.all(np.isfinite(p['elbow']))
    assert np.isnan(p['wrist'][2]).all() and np.isfinite(p['wrist'][[0, 1, 3, 4]]).all()


def test_unnormalised_input_is_normalised():
    q = segment_orientations_from_angles(RIGHT, random_angles(4, 10))
    scaled = {s: 3.0 * v for s, v in q.items()}
    np.testing.assert_allclose(joint_angles(RIGHT, scaled), joint_angles(RIGHT, q), atol=1e-12)


def test_bad_inputs_are_named():
    q = {s: Rotation.random(4, random_state=1).as_quat() for s in SEGMENTS}
    with pytest.raises(ValueError, match=r"missing for \['hand'\]"):
        joint_angles(RIGHT, {k: v for k, v in q.items() if k != 'hand'})
    with pytest.raises(ValueError, match='equal shapes'):
        joint_positions(RIGHT, {**q, 'hand': q['hand'][:3]})
    with pytest.raises(ValueError, match="mode 'fancy'"):
        joint_positions(RIGHT, q, 'fancy')
    with pytest.raises(ValueError, match='shape'):
        segment_orientations_from_angles(RIGHT, np.zeros((3, 6)))
    with pytest.raises(ValueError, match='side'):
        ArmModel(side='middle')
    with pytest.raises(ValueError, match='forearm_length_m'):
        ArmModel(forearm_length_m=-0.1)


def test_long_inputs_are_processed_across_chunk_boundaries_like_the_generic_code():
    from arm_tracking.kinematics import joint_angles_and_positions
    from arm_tracking.kinematics._soa import CHUNK

    n = 2 * CHUNK + 5
    theta = random_angles(8, n)
    q = segment_orientations_from_angles(RIGHT, theta)
    # Generic (..., 4) quaternion code as the reference for the orientations and positions.
    axes = RIGHT.joint_axes
    rot = [quat.from_axis_angle(axes[j], theta[:, j]) for j in range(7)]
    upper = quat.multiply(quat.multiply(rot[0], rot[1]), rot[2])
    fore = quat.multiply(upper, quat.multiply(rot[3], rot[4]))
    hand = quat.multiply(fore, quat.multiply(rot[5], rot[6]))
    for s, ref in zip(SEGMENTS, (upper, fore, hand), strict=True):
        np.testing.assert_allclose(q[s], ref, atol=1e-12)
    angles, positions = joint_angles_and_positions(RIGHT, q, 'constrained')
    np.testing.assert_allclose(angles, theta, atol=1e-9)
    elbow = quat.rotate(upper, [0, 0, -RIGHT.upper_arm_length_m])
    wrist = elbow + quat.rotate(fore, [0, 0, -RIGHT.forearm_length_m])
    np.testing.assert_allclose(positions['elbow'], elbow, atol=1e-12)
    np.testing.assert_allclose(positions['wrist'], wrist, atol=1e-12)
    np.testing.assert_allclose(joint_positions(RIGHT, q)['wrist'], wrist, atol=1e-12)


def test_empty_input_gives_empty_output():
    q = {s: np.zeros((0, 4)) for s in SEGMENTS}
    assert joint_angles(RIGHT, q).shape == (0, 7)
    assert joint_positions(RIGHT, q, 'constrained')['hand_tip'].shape == (0, 3)
    assert segment_orientations_from_angles(RIGHT, np.zeros((0, 7)))['hand'].shape == (0, 4)
