"""WitMotion 0x55 frames: scaling, grouping into samples, checksums, resync, a pty device."""

from __future__ import annotations

import math
import struct
import time

import numpy as np
import pytest
import serial
from scipy.spatial.transform import Rotation

from arm_tracking.imu import witmotion
from arm_tracking.imu.witmotion import WitMotionParser, encode_frame
from arm_tracking.simulation.imu_reading import ImuReading
from arm_tracking.simulation.witmotion_device import SimulatedWitMotion


def raw_frame(frame_type: int, values) -> bytes:
    """Built by hand from the WitMotion manual: 55 TYPE 4 x int16 LE, sum of 10 bytes."""
    body = bytes((0x55, frame_type)) + struct.pack('<4h', *values)
    return body + bytes((sum(body) & 0xFF,))


def test_scaling_of_each_frame_type():
    group = (
        raw_frame(0x51, (16384, 0, -2048, 2500))  # 8 g, 0, -1 g
        + raw_frame(0x52, (16384, 0, 0, 0))  # 1000 deg/s
        + raw_frame(0x59, (16384, 0, 0, 16384))  # w = z = 0.5 -> normalised
    )
    parser = WitMotionParser()
    samples = parser.feed(group + group[:11])  # the repeat of 0x51 closes the first group
    assert len(samples) == 1
    s = samples[0]
    assert s.linear_acceleration_m_s2 == pytest.approx((8 * 9.80665, 0, -9.80665))
    assert s.angular_velocity_rad_s == pytest.approx((math.radians(1000), 0, 0))
    assert s.orientation_xyzw == pytest.approx((0, 0, math.sqrt(0.5), math.sqrt(0.5)))
    # from the second group on, the learnt last type closes a group without waiting
    assert len(parser.feed(group[11:])) == 1


def test_angle_frame_gives_orientation_when_no_quaternion():
    roll, pitch, yaw = 10.0, -20.0, 135.0
    raw = [round(a / 180 * 32768) for a in (roll, pitch, yaw)]
    frame = raw_frame(0x53, (*raw, 0))
    s = WitMotionParser().feed(frame + frame)[0]
    expected = Rotation.from_euler('ZYX', [yaw, pitch, roll], degrees=True)
    assert (Rotation.from_quat(s.orientation_xyzw) * expected.inv()).magnitude() < 1e-3


def test_bad_checksum_and_garbage_lose_only_their_frames():
    a = raw_frame(0x51, (0, 0, 2048, 0))
    g = raw_frame(0x52, (0, 0, 100, 0))
    bad = bytearray(g)
    bad[4] ^= 0x40
    parser = WitMotionParser()
    out = parser.feed(a + g + b'\x55\x00junk' + a + bytes(bad) + a + g + a)
    assert parser.counters.checksum_errors == 1
    assert parser.counters.skipped_bytes == len(b'\x55\x00junk') + len(bad)
    assert [s.angular_velocity_rad_s is not None for s in out] == [True, False, True]


def test_encoder_round_trip():
    q = Rotation.from_euler('xyz', [0.2, -0.4, 1.0]).as_quat()
    data = witmotion.encode_sample([0.5, -1.0, 9.8], [0.1, 0.2, -0.3], q, day_s=3600.25)
    (s,) = WitMotionParser().feed(data + encode_frame(witmotion.TIME, (0, 0, 0, 0)))
    assert s.device_time_s == pytest.approx(3600.25)
    assert s.linear_acceleration_m_s2 == pytest.approx([0.5, -1.0, 9.8], abs=5e-3)
    assert s.angular_velocity_rad_s == pytest.approx([0.1, 0.2, -0.3], abs=2e-3)
    assert abs(np.dot(s.orientation_xyzw, q)) == pytest.approx(1.0, abs=1e-6)


def test_simulated_witmotion_on_a_pty_with_corruption():
    def source(t_s: float) -> ImuReading:
        return ImuReading(
            np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 9.81]), np.array([0, 0, 0.5])
        )

    device = SimulatedWitMotion(source, rate_hz=50.0, corruption_rate=0.01, seed=5)
    device.start()
    try:
        port = serial.Serial(device.port, 115200, timeout=0.05)
        parser = WitMotionParser()
        samples = []
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            samples += parser.feed(port.read(max(1, port.in_waiting)))
        port.close()
    finally:
        device.stop()
    complete = [s for s in samples if s.angular_velocity_rad_s and s.linear_acceleration_m_s2]
    assert len(samples) >= 35
    assert parser.counters.checksum_errors + parser.counters.skipped_bytes > 0
    for s in complete:  # corrupted frames never leak wrong numbers
        assert s.angular_velocity_rad_s == pytest.approx((0, 0, 0.5), abs=2e-3)
        assert s.linear_acceleration_m_s2 == pytest.approx((0, 0, 9.81), abs=5e-3)
    times = [s.device_time_s for s in samples if s.device_time_s is not None]
    assert np.all(np.diff(times) > 0)
