"""The home-made Bluetooth IMU's line protocol: formats, units, checksums, malformed lines."""

from __future__ import annotations

import math
import time

import pytest
import serial

from arm_tracking.imu.line_protocol import LineFormat, LineImuParser, format_line, nmea_checksum
from arm_tracking.simulation.imu_reading import ImuReading
from arm_tracking.simulation.line_imu_device import SimulatedLineImu


def with_checksum(body: str) -> bytes:
    return f'${body}*{nmea_checksum(body):02X}\r\n'.encode()


def test_default_line_parses_to_si_units_and_xyzw():
    parser = LineImuParser()
    line = with_checksum('AIMU,1500,0.1,0.2,9.8,0.01,0.02,0.03,0.8,0,0,0.6')
    (s,) = parser.feed(line)
    assert s.device_time_s == pytest.approx(1.5)
    assert s.linear_acceleration_m_s2 == pytest.approx((0.1, 0.2, 9.8))
    assert s.angular_velocity_rad_s == pytest.approx((0.01, 0.02, 0.03))
    assert s.orientation_xyzw == pytest.approx((0.0, 0.0, 0.6, 0.8))


def test_field_order_and_units_are_configurable():
    fmt = LineFormat(
        fields=('seq', 'qx', 'qy', 'qz', 'qw', 'gx', 'gy', 'gz', 'ax', 'ay', 'az', '_', 't'),
        tag='',
        time_unit='us',
        acceleration_unit='g',
        rate_unit='deg/s',
        checksum='ignore',
    )
    parser = LineImuParser(fmt)
    (s,) = parser.feed(b'7,0,0,0,2,90,0,-180,0,0,1,123,2500000\n')
    assert s.sequence == 7
    assert s.device_time_s == pytest.approx(2.5)
    assert s.orientation_xyzw == pytest.approx((0, 0, 0, 1))  # normalised
    assert s.angular_velocity_rad_s == pytest.approx((math.pi / 2, 0, -math.pi))
    assert s.linear_acceleration_m_s2 == pytest.approx((0, 0, 9.80665))


def test_malformed_lines_are_counted_by_reason_and_skipped():
    parser = LineImuParser(LineFormat(checksum='required'))
    good = with_checksum('AIMU,10,0,0,9.8,0,0,0,1,0,0,0')
    lines = [
        good,
        b'$AIMU,11,0,0,9.8,0,0,0,1,0,0,0*00\r\n',  # wrong checksum
        b'$AIMU,12,0,0,9.8,0,0,0,1,0,0,0\r\n',  # checksum required but missing
        with_checksum('AIMU,13,0,0,9.8,0,0,0,1,0'),  # fields missing
        with_checksum('AIMU,14,0,zero,9.8,0,0,0,1,0,0,0'),  # not a number
        b'AIMU,15,0\r\n',  # no $
        b'\xff\xfe\r\n',  # binary noise
        with_checksum('XIMU,16,0,0,9.8,0,0,0,1,0,0,0'),  # another sentence
        good.replace(b'10', b'17'),  # checksum of a different line: counted as bad
        with_checksum('AIMU,18,0,0,9.8,0,0,0,1,0,0,0'),
    ]
    samples = parser.feed(b''.join(lines))
    assert [round(s.device_time_s * 1000) for s in samples] == [10, 18]
    assert parser.counters.malformed == {
        'checksum': 2,
        'checksum_missing': 1,
        'field_count': 1,
        'not_a_number': 1,
        'no_tag': 1,
        'not_ascii': 1,
        'wrong_tag': 1,
    }
    assert parser.counters.checksum_errors == 2


def test_a_runaway_line_is_dropped_without_losing_the_next():
    parser = LineImuParser()
    good = with_checksum('AIMU,20,0,0,9.8,0,0,0,1,0,0,0')
    out = parser.feed(b'x' * 2000) + parser.feed(b'tail of it\n' + good)
    assert len(out) == 1 and parser.counters.malformed == {'too_long': 1}


def test_format_line_is_parsed_back():
    fmt = LineFormat(fields=('t', 'ax', 'ay', 'az', 'mx', 'my', 'mz'), magnetic_unit='gauss')
    line = format_line(
        fmt, {'t': 3.25, 'ax': 1.0, 'ay': -2.0, 'az': 9.5, 'mx': 2e-5, 'my': 0.0, 'mz': -4e-5}
    )
    (s,) = LineImuParser(fmt).feed(line)
    assert s.device_time_s == pytest.approx(3.25)
    assert s.magnetic_field_tesla == pytest.approx((2e-5, 0.0, -4e-5))
    assert s.orientation_xyzw is None


def test_bad_format_configuration_is_rejected_by_name():
    with pytest.raises(ValueError, match='unknown line fields'):
        LineFormat(fields=('t', 'speed'))
    with pytest.raises(ValueError, match='acceleration_unit'):
        LineFormat(acceleration_unit='ft/s2')


def test_simulated_device_on_a_pty_at_60_hz_with_damaged_lines():
    def source(t_s: float) -> ImuReading:
        import numpy as np

        return ImuReading(
            np.array([0.0, 0.0, math.sin(0.1 * t_s), math.cos(0.1 * t_s)]),
            np.array([0.0, 0.0, 9.81]),
            np.array([0.0, 0.0, 0.2]),
        )

    device = SimulatedLineImu(source, malformed_rate=0.1, bad_checksum_rate=0.1, seed=2)
    device.start()
    try:
        # pyserial flushes the input when it opens the port: hold the stream until then, so
        # every line counted below reaches the parser whole
        device.streaming = False
        time.sleep(0.05)  # what was already written drains into the pty, to be flushed
        port = serial.Serial(device.port, 115200, timeout=0.05)
        before = len(device.emitted_samples())
        device.streaming = True
        parser = LineImuParser()
        samples = []
        deadline = time.monotonic() + 1.2
        while time.monotonic() < deadline:
            samples += parser.feed(port.read(max(1, port.in_waiting)))
        device.streaming = False  # stop emitting, then drain what is in flight
        while data := port.read(4096):
            samples += parser.feed(data)
        port.close()
    finally:
        device.stop()
    sent = device.emitted_samples()[before:]
    damaged = {e.label for e in sent} & device.damaged
    assert len(sent) >= 30 and damaged
    c = parser.counters
    assert len(samples) + c.malformed_lines == len(sent)
    assert c.malformed_lines == len(damaged)
    for s in samples:
        assert s.angular_velocity_rad_s == pytest.approx((0, 0, 0.2))
        assert s.orientation_xyzw[2] == pytest.approx(math.sin(0.1 * s.device_time_s), abs=2e-3)
