"""N-pose calibration: mounting rotations, heading alignment, moved-window rejection, torso."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from arm_tracking.geometry import quaternion as quat
from arm_tracking.kinematics import (
    SEGMENTS,
    ArmModel,
    Calibration,
    CalibrationError,
    joint_positions,
    segment_orientations_from_angles,
)

MODEL = ArmModel()
WINDOW = 200  # samples in the simulated N-pose window


def yaw(angle_rad: float) -> np.ndarray:
    return quat.from_axis_angle([0.0, 0.0, 1.0], angle_rad)


def tilt(rng: np.random.Generator, max_rad: float) -> np.ndarray:
    """A rotation about a random horizontal axis (no component about the segment's long axis)."""
    phi = rng.uniform(0, 2 * np.pi)
    return quat.from_axis_angle([np.cos(phi), np.sin(phi), 0.0], rng.uniform(-max_rad, max_rad))


def sensor_readings(truth: dict, headings: dict, mountings: dict) -> dict:
    """q_Wi_S = heading_i ⊗ q_base_segment ⊗ mounting_i (each sensor has its own world heading)."""
    return {s: quat.multiply(quat.multiply(headings[s], truth[s]), mountings[s]) for s in truth}


def session(seed: int, n: int = 300) -> dict:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-1.2, 1.2, (n, 7))
    theta[:WINDOW] = rng.normal(0.0, 0.002, (WINDOW, 7))  # standing still in the N-pose
    return segment_orientations_from_angles(MODEL, theta)


def max_error_rad(a: dict, b: dict) -> float:
    return max(float(np.max(quat.angle_between(a[s], b[s]))) for s in SEGMENTS)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_known_mountings_and_unknown_headings_are_recovered(seed):
    rng = np.random.default_rng(seed)
    truth = session(seed)
    base_heading = rng.uniform(-np.pi, np.pi)
    headings = {s: yaw(base_heading + rng.uniform(-np.pi, np.pi)) for s in SEGMENTS}
    mountings = {s: Rotation.random(random_state=rng).as_quat() for s in SEGMENTS}
    sensors = sensor_readings(truth, headings, mountings)
    window = {s: q[:WINDOW] for s, q in sensors.items()}
    cal = Calibration.from_npose(window, mounting=mountings)
    got = cal.segment_orientations(sensors)
    # The window itself was not perfectly still (σ 0.002 rad), so allow a little.
    assert max_error_rad(got, truth) < 0.01
    for s in SEGMENTS:
        expected = quat.angle_between(headings[s], yaw(0.0))
        assert abs(quat.angle_between(cal.segments[s].heading, yaw(0.0))) == pytest.approx(
            float(expected), abs=0.01
        )


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_unknown_tilt_mountings_are_recovered_exactly(seed):
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-1.2, 1.2, (100, 7))
    truth = segment_orientations_from_angles(MODEL, theta)
    npose = segment_orientations_from_angles(MODEL, np.zeros((WINDOW, 7)))
    headings = {s: yaw(rng.uniform(-np.pi, np.pi)) for s in SEGMENTS}
    mountings = {s: tilt(rng, 0.6) for s in SEGMENTS}  # config says identity
    cal = Calibration.from_npose(sensor_readings(npose, headings, mountings))
    got = cal.segment_orientations(sensor_readings(truth, headings, mountings))
    assert max_error_rad(got, truth) < 1e-9
    for s in SEGMENTS:
        assert cal.segments[s].tilt_rad == pytest.approx(
            float(quat.angle_between(mountings[s], quat.identity())), abs=1e-9
        )
    p_true = joint_positions(MODEL, truth)
    p_got = joint_positions(MODEL, got)
    np.testing.assert_allclose(p_got['hand_tip'], p_true['hand_tip'], atol=1e-9)


def test_rotation_about_the_long_axis_is_documented_as_unobservable():
    """A mounting twist about the segment axis looks like heading: the recovered orientations
    are the truth conjugated by that twist (the error the module docstring states)."""
    theta = np.random.default_rng(5).uniform(-1, 1, (50, 7))
    truth = segment_orientations_from_angles(MODEL, theta)
    npose = segment_orientations_from_angles(MODEL, np.zeros((10, 7)))
    twist = {s: yaw(0.3) for s in SEGMENTS}
    ident = {s: quat.identity() for s in SEGMENTS}
    cal = Calibration.from_npose(sensor_readings(npose, ident, twist))
    got = cal.segment_orientations(sensor_readings(truth, ident, twist))
    expected = {s: quat.multiply(quat.multiply(yaw(-0.3), q), yaw(0.3)) for s, q in truth.items()}
    assert max_error_rad(got, expected) < 1e-9
    assert max_error_rad(got, truth) > 0.05


def test_every_segment_is_identity_in_the_npose_window():
    rng = np.random.default_rng(9)
    sensors = {s: Rotation.random(random_state=rng).as_quat() * np.ones((30, 1)) for s in SEGMENTS}
    cal = Calibration.from_npose(sensors)
    for q in cal.segment_orientations(sensors).values():
        np.testing.assert_allclose(np.abs(q[:, 3]), 1.0, atol=1e-12)


def test_moving_window_is_rejected_naming_segment_and_rate():
    sensors = {s: np.tile(quat.identity(), (WINDOW, 1)) for s in SEGMENTS}
    rates = {s: np.zeros((WINDOW, 3)) for s in SEGMENTS}
    rates['forearm'][120:140] = [0.0, 0.9, 0.0]
    with pytest.raises(CalibrationError, match=r"'forearm' moved.*0\.900 rad/s.*limit 0\.200"):
        Calibration.from_npose(sensors, rates)
    # The same window passes with a looser limit.
    Calibration.from_npose(sensors, rates, max_rate_rad_s=1.0)


def test_orientation_spread_is_rejected_without_rates():
    sensors = {s: np.tile(quat.identity(), (WINDOW, 1)) for s in SEGMENTS}
    sensors['hand'] = quat.from_axis_angle([1.0, 0.0, 0.0], np.linspace(0.0, 0.5, WINDOW))
    with pytest.raises(CalibrationError, match=r"'hand' moved.*spread"):
        Calibration.from_npose(sensors)


def test_missing_and_invalid_segments_are_named():
    ok = np.tile(quat.identity(), (10, 1))
    with pytest.raises(CalibrationError, match=r"segment\(s\) \['hand'\]"):
        Calibration.from_npose({'upper_arm': ok, 'forearm': ok})
    with pytest.raises(CalibrationError, match="'forearm' has no valid"):
        Calibration.from_npose({'upper_arm': ok, 'forearm': np.zeros((10, 4)), 'hand': ok})
    with pytest.raises(CalibrationError, match='unknown segment'):
        Calibration.from_npose({s: ok for s in SEGMENTS}, mounting={'elbow': quat.identity()})
    with pytest.raises(CalibrationError, match='upside down'):
        Calibration.from_npose(
            {s: ok for s in SEGMENTS}, mounting={'hand': quat.from_axis_angle([1, 0, 0], np.pi)}
        )


def test_invalid_samples_in_the_window_are_skipped():
    ok = np.tile(yaw(0.4), (10, 1))
    bad = ok.copy()
    bad[3] = np.nan
    cal = Calibration.from_npose({'upper_arm': ok, 'forearm': bad, 'hand': ok})
    assert cal.segments['forearm'].samples == 9
    assert cal.segments['forearm'].heading_rad == pytest.approx(0.4)


def test_torso_rotation_does_not_move_the_arm():
    rng = np.random.default_rng(21)
    theta = rng.uniform(-1, 1, (80, 7))
    truth = segment_orientations_from_angles(MODEL, theta)
    torso = Rotation.random(80, random_state=rng).as_quat()  # the body turns and bends
    headings = {s: yaw(rng.uniform(-3, 3)) for s in (*SEGMENTS, 'torso')}
    mountings = {s: Rotation.random(random_state=rng).as_quat() for s in (*SEGMENTS, 'torso')}
    world = {s: quat.multiply(torso, q) for s, q in truth.items()}  # arm carried by the torso
    world['torso'] = torso
    npose = {s: np.tile(quat.identity(), (10, 1)) for s in (*SEGMENTS, 'torso')}
    cal = Calibration.from_npose(sensor_readings(npose, headings, mountings), mounting=mountings)
    assert cal.has_torso
    got = cal.segment_orientations(sensor_readings(world, headings, mountings))
    assert set(got) == set(SEGMENTS)
    assert max_error_rad(got, truth) < 1e-9


def test_identity_calibration_applies_only_the_mounting():
    m = {'forearm': quat.from_axis_angle([0, 0, 1], 0.5)}
    cal = Calibration.identity(m)
    assert cal.is_identity and 'not calibrated' in cal.summary()
    truth = segment_orientations_from_angles(MODEL, np.full((5, 7), 0.3))
    sensors = {**truth, 'forearm': quat.multiply(truth['forearm'], m['forearm'])}
    assert max_error_rad(cal.segment_orientations(sensors), truth) < 1e-12


def test_summary_reports_heading_and_tilt():
    sensors = {s: np.tile(yaw(np.pi / 2), (10, 1)) for s in SEGMENTS}
    text = Calibration.from_npose(sensors).summary()
    assert 'upper_arm: heading +90.0 deg' in text and 'tilt correction 0.0 deg' in text


def flexion_pose(n: int) -> dict:
    """The straight arm raised forward by 80°: every segment turned about (0, −1, 0)."""
    theta = np.zeros((n, 7))
    theta[:, 0] = np.radians(80.0)
    return segment_orientations_from_angles(MODEL, theta)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_two_pose_calibration_recovers_full_mountings_without_config(seed):
    rng = np.random.default_rng(seed)
    truth = segment_orientations_from_angles(MODEL, rng.uniform(-1.2, 1.2, (100, 7)))
    npose = segment_orientations_from_angles(MODEL, np.zeros((WINDOW, 7)))
    headings = {s: yaw(rng.uniform(-np.pi, np.pi)) for s in SEGMENTS}
    # Arbitrary mountings, including rotation about the segment's long axis; config unknown.
    mountings = {s: Rotation.random(random_state=rng).as_quat() for s in SEGMENTS}
    cal = Calibration.from_two_poses(
        sensor_readings(npose, headings, mountings),
        sensor_readings(flexion_pose(WINDOW), headings, mountings),
    )
    got = cal.segment_orientations(sensor_readings(truth, headings, mountings))
    assert max_error_rad(got, truth) < 1e-9
    for s in SEGMENTS:
        assert quat.angle_between(cal.segments[s].mounting, mountings[s]) < 1e-9
    # The N-pose alone cannot see the long-axis part of these mountings.
    npose_only = Calibration.from_npose(sensor_readings(npose, headings, mountings))
    assert (
        max_error_rad(
            npose_only.segment_orientations(sensor_readings(truth, headings, mountings)), truth
        )
        > 1e-3
    )


def test_two_pose_calibration_refuses_a_second_pose_too_close_or_moving():
    npose = segment_orientations_from_angles(MODEL, np.zeros((20, 7)))
    barely = np.zeros((20, 7))
    barely[:, 0] = 0.1
    with pytest.raises(CalibrationError, match=r"'upper_arm' turned only 5\.7 deg"):
        Calibration.from_two_poses(npose, segment_orientations_from_angles(MODEL, barely))
    rates = {s: np.zeros((20, 3)) for s in SEGMENTS}
    moving = {**rates, 'hand': np.full((20, 3), 0.5)}
    with pytest.raises(CalibrationError, match=r"second pose rejected: segment 'hand' moved"):
        Calibration.from_two_poses(npose, flexion_pose(20), (rates, moving))
    with pytest.raises(CalibrationError, match='near-vertical axis'):
        twisted = {s: np.tile(yaw(1.0), (20, 1)) for s in SEGMENTS}
        Calibration.from_two_poses(npose, twisted)
