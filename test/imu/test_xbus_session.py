"""Configuring the simulated MTi over a real pty with pyserial: the whole Xbus conversation."""

from __future__ import annotations

import itertools
import time

import pytest
import serial

from arm_tracking.imu.xbus_config import driver_output_configuration, required_baud
from arm_tracking.imu.xbus_ids import ErrorCode, Mid, Xdi
from arm_tracking.imu.xbus_session import XbusSession, XbusSessionError
from arm_tracking.simulation.xsens_device import SimulatedXsens


@pytest.fixture
def device():
    sim = SimulatedXsens(baud=115200, ignore_config_after_power_up=2)
    sim.start()
    yield sim
    sim.stop()


def read_for(session: XbusSession, seconds: float):
    messages = session.pending_messages()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        port = session.port
        messages += session.reader.feed(port.read(max(1, port.in_waiting)))
    return messages


def test_400_hz_needs_460800_baud():
    settings = driver_output_configuration(400)
    assert required_baud(settings) == 460800
    assert required_baud(driver_output_configuration(100)) <= 230400


def test_configure_retries_goto_config_switches_baud_and_streams(device):
    port = serial.Serial(device.port, 115200, timeout=0.05)
    try:
        session = XbusSession(port)
        info = session.configure(400)
        assert (info.device_id, info.product_code) == ('077002A1', 'MTi-G-700-2A8G4')
        assert info.firmware.startswith('1.8.2')
        assert info.baud == 460800 == port.baudrate == device.baud
        assert {s.xdi for s in info.output_configuration} >= {
            Xdi.QUATERNION,
            Xdi.ACCELERATION,
            Xdi.RATE_OF_TURN,
            Xdi.MAGNETIC_FIELD,
            Xdi.PACKET_COUNTER,
            Xdi.SAMPLE_TIME_FINE,
        }
        # the device ignored the first two GoToConfig after power-up and after the reset
        assert device.received.count(Mid.GO_TO_CONFIG) >= 3
        assert Mid.SET_BAUDRATE in device.received and Mid.RESET in device.received
        data = [m.data for m in read_for(session, 0.5) if m.data is not None]
    finally:
        port.close()
    assert len(data) >= 100
    counters = [d['packet_counter'] for d in data]
    assert counters == list(range(counters[0], counters[0] + len(counters)))
    ticks = [d['sample_time_fine'] for d in data]
    assert {b - a for a, b in itertools.pairwise(ticks)} == {25}  # 400 Hz of 10 kHz
    with_mag = [d for d in data if 'magnetic_field' in d]
    assert 0.2 < len(with_mag) / len(data) < 0.3  # 100 Hz of 400 Hz
    assert session.reader.counters.checksum_errors == 0


def test_a_baud_rate_too_low_shows_as_data_overflow_and_gaps(device):
    port = serial.Serial(device.port, 115200, timeout=0.05)
    try:
        session = XbusSession(port)
        session.configure(400, baud=115200)  # forced: cannot carry 400 Hz
        read_for(session, 1.2)
    finally:
        port.close()
    counters = session.reader.counters
    assert counters.errors_by_code.get(ErrorCode.DATA_OVERFLOW, 0) >= 1
    assert counters.packet_counter_gaps > 100


def test_listen_only_reads_a_device_configured_elsewhere():
    device = SimulatedXsens(rate_hz=100.0, baud=115200, wakeup_window_s=0.05)
    device.start()
    try:
        port = serial.Serial(device.port, 115200, timeout=0.05)
        session = XbusSession(port)
        data = [m.data for m in read_for(session, 0.6) if m.data is not None]
        port.close()
    finally:
        device.stop()
    assert len(data) >= 30
    assert all('quaternion_xyzw' in d for d in data)
    assert Mid.GO_TO_CONFIG not in device.received


def test_a_silent_port_fails_with_a_clear_message(device):
    device.unplug()
    device.replug()
    port = serial.Serial(device.port, 115200, timeout=0.02)
    device.ignore_config_after_power_up = 100
    try:
        session = XbusSession(port, reply_timeout_s=0.05, config_attempts=3)
        with pytest.raises(XbusSessionError, match='GoToConfig: no acknowledgement after 3'):
            session.go_to_config()
    finally:
        port.close()
