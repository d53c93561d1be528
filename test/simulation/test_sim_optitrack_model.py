"""OptiTrack model: the stated Sim(3) and clock, Y-up frame, sub-mm noise, occlusion gaps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from arm_tracking.simulation.optitrack_model import OptiTrackConfig
from arm_tracking.simulation.session import Session, SessionConfig


@pytest.fixture(scope='module')
def session() -> Session:
    config = SessionConfig(
        duration_s=30.0,
        seed=21,
        imu_rate_hz=100.0,
        optitrack=OptiTrackConfig(rate_hz=180.0, occlusions_per_min=12.0),
        optitrack_frame='y_up',
    )
    return Session(config)


def test_positions_follow_the_stated_transform_and_clock(session: Session) -> None:
    """p_motive = s R p_arm_base + T at the instant t_imu = (t_motive − offset) / (1 + skew)."""
    first, count = session.optitrack.frame_range()
    frames = session.optitrack_samples(first, count)
    clock, sim3 = session.optitrack.clock, session.optitrack.to_motive
    instants = (frames.t_s - clock.offset_s) / (1.0 + clock.skew)
    truth = session.truth.joint_positions_arm_base(instants)
    expected = sim3.scale * sim3.rotation.apply(truth['elbow']) + sim3.translation_m
    body = frames.bodies['elbow']
    error = body.position_m - expected
    assert np.sqrt(np.mean(error**2)) < 5e-4  # sub-millimetre
    assert np.std(error) > 1e-5  # but not noise-free
    assert 0.99 < sim3.scale < 1.01 and sim3.scale != 1.0
    assert clock.offset_s != 0.0 and clock.skew != 0.0
    np.testing.assert_allclose(np.diff(frames.t_s), 1.0 / 180.0)


def test_motive_frame_is_y_up(session: Session) -> None:
    """In the N-pose the arm hangs along gravity: wrist below shoulder along Motive's −y."""
    frames = session.optitrack_samples(session.optitrack.frame_range()[0] + 10, 1)
    down = frames.bodies['wrist'].position_m[0] - frames.bodies['shoulder'].position_m[0]
    down /= np.linalg.norm(down)
    assert down[1] < -0.99


def test_occlusion_gaps_are_present(session: Session) -> None:
    first, count = session.optitrack.frame_range()
    frames = session.optitrack_samples(first, count)
    valid = np.stack([b.tracking_valid for b in frames.bodies.values()])
    assert np.all(valid[:, : int(3.0 * 180.0)])  # none during the N-pose
    assert 0.5 < valid.mean() < 0.999
    changes = np.sum(np.diff(valid.astype(int), axis=1) == -1, axis=1)
    assert np.all(changes >= 1)


def test_markers_surround_the_rigid_body_at_fixed_distances(session: Session) -> None:
    frames = session.optitrack_samples(2000, 500)
    body = frames.bodies['wrist']
    distances = np.linalg.norm(body.markers_m - body.true_position_m[:, None, :], axis=2)
    assert np.all(np.ptp(distances, axis=0) < 0.004)
    assert np.all(distances > 0.02)
    orientation = Rotation.from_quat(body.orientation_xyzw)
    assert np.allclose(np.linalg.norm(orientation.as_quat(), axis=1), 1.0)


def test_bag_frame_is_the_bridge_conversion_of_the_motive_frame() -> None:
    """The simulated bag's Z-up optitrack frame is what natnet_bridge publishes (up_axis y)."""
    from arm_tracking.natnet.bridge import y_up_to_z_up_position
    from arm_tracking.simulation.optitrack_model import Z_UP_FROM_MOTIVE_Y_UP

    for axis in np.eye(3):
        converted = y_up_to_z_up_position((axis[0], axis[1], axis[2]))
        np.testing.assert_allclose(Z_UP_FROM_MOTIVE_Y_UP @ axis, converted)
