"""Live sources and the simulated rig: device time anchored on one session clock, N-pose held
until the motion starts, real ptys behind stable links."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from arm_tracking.simulation.live_sources import LiveImuSource, LiveMotiveSource, SessionClock
from arm_tracking.simulation.optitrack_model import OptiTrackConfig
from arm_tracking.simulation.rig import SimulatedRig
from arm_tracking.simulation.session import Session, SessionConfig


@pytest.fixture(scope='module')
def session() -> Session:
    config = SessionConfig(
        duration_s=10.0,
        seed=2,
        imu_rate_hz=100.0,
        optitrack=OptiTrackConfig(rate_hz=120.0, offset_s=0.0, skew=0.0),
    )
    return Session(config)


def test_imu_source_serves_the_motion_at_the_instant_the_device_time_stands_for(
    session: Session,
) -> None:
    clock = SessionClock()
    source = LiveImuSource(session, 'forearm', clock)
    clock.start_monotonic_s = time.monotonic() - 5.0  # the motion started 5 s ago
    # the device powered up at session time 5.004 s: 0.4 of a 100 Hz grid step after a sample
    source.reanchor(clock.start_monotonic_s + 5.004, 1.0)
    later = source(1.0)  # one device-second later: session t = 6.004 s
    expected = session.imu_samples('forearm', 0, 700)
    w = expected.angular_velocity_rad_s
    np.testing.assert_allclose(later.rate_of_turn_rad_s, 0.6 * w[600] + 0.4 * w[601], atol=1e-12)
    q = expected.orientation_xyzw
    nearest = min(np.linalg.norm(later.orientation_xyzw - q[k]) for k in (600, 601))
    assert 0 < nearest < np.linalg.norm(q[600] - q[601])  # between the two grid samples
    assert later.magnetic_field_tesla is not None
    assert source.samples_served == 1


def test_a_source_never_told_anchors_at_its_first_call(session: Session) -> None:
    clock = SessionClock()
    source = LiveImuSource(session, 'forearm', clock)
    clock.start_monotonic_s = time.monotonic() - 5.0
    first = source(0.0)  # device t = 0 is now: session t = 5 s
    expected = session.imu_samples('forearm', 0, 700)
    k_first = int(
        np.argmin(np.linalg.norm(expected.orientation_xyzw - first.orientation_xyzw, axis=1))
    )
    assert abs(k_first - 500) <= 2


def test_before_the_motion_starts_the_arm_holds_the_first_n_pose_sample(session: Session) -> None:
    clock = SessionClock()
    source = LiveImuSource(session, 'hand', clock)
    clock.start_monotonic_s = time.monotonic() + 60.0  # starts in a minute
    a, b = source(0.0), source(3.0)
    first = session.imu_samples('hand', 0, 1)
    np.testing.assert_allclose(a.orientation_xyzw, first.orientation_xyzw[0])
    np.testing.assert_allclose(b.orientation_xyzw, first.orientation_xyzw[0])


def test_motive_source_gives_every_rigid_body_in_motive_frame(session: Session) -> None:
    clock = SessionClock()
    source = LiveMotiveSource(session, clock)
    states = source(0.0)
    assert [s.name for s in states] == ['shoulder', 'elbow', 'wrist']
    frame = session.optitrack_samples(0, 1)
    for state in states:
        np.testing.assert_allclose(
            state.position_m, frame.bodies[state.name].position_m[0], atol=1e-3
        )
        assert state.markers_m is not None and state.markers_m.shape == (4, 3)
    assert source.valid_frames == {'shoulder': 1, 'elbow': 1, 'wrist': 1}
    with pytest.raises(ValueError, match='no IMU on'):
        LiveImuSource(session, 'torso', clock)


def test_rig_links_each_imu_pty_at_a_stable_path(tmp_path: Path) -> None:
    config = SessionConfig(duration_s=6.0, imu_rate_hz=50.0)
    rig = SimulatedRig(config, link_dir=tmp_path / 'links')
    rig.start()
    try:
        for segment, path in rig.imu_ports.items():
            assert path == str(tmp_path / 'links' / segment)
            assert os.path.realpath(path).startswith('/dev/pts/')
        assert rig.motive.command_port > 0
    finally:
        rig.stop()
    assert not any((tmp_path / 'links').iterdir())


def test_motive_tells_its_source_when_frame_zero_was_exposed() -> None:
    from arm_tracking.simulation.motive_server import SimulatedMotive

    class Recorder:
        def __init__(self) -> None:
            self.anchors: list[tuple[float, float]] = []

        def reanchor(self, zero_monotonic_s: float, host_s_per_device_s: float) -> None:
            self.anchors.append((zero_monotonic_s, host_s_per_device_s))

        def __call__(self, t_s: float) -> list:
            return []

    source = Recorder()
    before = time.monotonic()
    with SimulatedMotive(source, rate_hz=120.0, server_address='127.0.0.1'):
        after = time.monotonic()
    assert len(source.anchors) == 1
    zero, rate = source.anchors[0]
    assert before <= zero <= after and rate == 1.0
