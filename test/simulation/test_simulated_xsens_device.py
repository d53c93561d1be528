"""The simulated MTi behaves like the documented device on its pty (raw Xbus over pyserial)."""

from __future__ import annotations

import struct
import time

import pytest
import serial

from arm_tracking.imu.xbus_ids import ErrorCode, Mid, Xdi
from arm_tracking.imu.xbus_messages import OutputSetting, cmd, cmd_set_output_configuration
from arm_tracking.imu.xbus_reader import XbusReader
from arm_tracking.simulation.imu_reading import still_reading
from arm_tracking.simulation.xsens_device import SimulatedXsens


class CountingSource:
    def __init__(self) -> None:
        self.reanchors = 0

    def __call__(self, t_s: float):
        return still_reading(t_s)

    def reanchor(self, zero_monotonic_s: float, host_s_per_device_s: float) -> None:
        assert zero_monotonic_s <= time.monotonic() and host_s_per_device_s == 1.0
        self.reanchors += 1


def exchange(port, reader, frame: bytes, expect: int, timeout_s: float = 1.0):
    port.write(frame)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for m in reader.feed(port.read(max(1, port.in_waiting))):
            if m.mid in (expect, Mid.ERROR):
                return m
    raise AssertionError(f'no answer 0x{expect:02X} to {frame.hex()}')


@pytest.fixture
def link():
    source = CountingSource()
    device = SimulatedXsens(source, ignore_config_after_power_up=0, wakeup_window_s=0.05)
    device.start()
    port = serial.Serial(device.port, 921600, timeout=0.02)
    yield device, port, XbusReader(), source
    port.close()
    device.stop()


def test_power_up_sends_wakeup_then_measures_with_stored_configuration(link):
    device, port, reader, _ = link
    # The WakeUp of start() went out before pyserial opened (and so flushed) the port; a Reset
    # is the same power-up with the port already open.
    port.write(cmd(Mid.RESET))
    deadline = time.monotonic() + 2.0
    messages = []
    while time.monotonic() < deadline and sum(m.data is not None for m in messages) < 10:
        messages += reader.feed(port.read(max(1, port.in_waiting)))
    mids = [m.mid for m in messages]
    assert Mid.RESET_ACK in mids
    after_reset = messages[mids.index(Mid.RESET_ACK) + 1 :]
    assert after_reset[0].mid == Mid.WAKE_UP
    data = [m.data for m in after_reset if m.data is not None]
    assert len(data) >= 10 and 'quaternion_xyzw' in data[0]
    assert data[0]['packet_counter'] == 0  # a fresh power-up
    assert device.mode == 'measurement'


def test_config_mode_answers_and_rejects_what_the_device_would(link):
    device, port, reader, _ = link
    assert exchange(port, reader, cmd(Mid.GO_TO_CONFIG), Mid.GO_TO_CONFIG_ACK).mid == (
        Mid.GO_TO_CONFIG_ACK
    )
    too_fast = [OutputSetting(Xdi.MAGNETIC_FIELD, 400)]  # the magnetometer tops out at 100 Hz
    answer = exchange(port, reader, cmd_set_output_configuration(too_fast), 0xC1)
    assert answer.mid == Mid.ERROR and answer.payload[0] == ErrorCode.INVALID_PARAMETER
    answer = exchange(port, reader, cmd(0x7E), 0x7F)  # no such message
    assert answer.mid == Mid.ERROR and answer.payload[0] == ErrorCode.INVALID_MESSAGE
    flags = exchange(port, reader, cmd(Mid.SET_OPTION_FLAGS, struct.pack('>II', 0x20, 0)), 0x49)
    assert struct.unpack('>I', flags.payload)[0] == 0x20 == device.option_flags
    ok = [
        OutputSetting(Xdi.PACKET_COUNTER, 0xFFFF),
        OutputSetting(Xdi.EULER_ANGLES, 50),
        OutputSetting(Xdi.FREE_ACCELERATION | 0x3, 50),  # Float64
        OutputSetting(Xdi.DELTA_Q, 50),
    ]
    ack = exchange(port, reader, cmd_set_output_configuration(ok), 0xC1)
    assert ack.mid == Mid.SET_OUTPUT_CONFIGURATION_ACK
    exchange(port, reader, cmd(Mid.GO_TO_MEASUREMENT), Mid.GO_TO_MEASUREMENT_ACK)
    deadline = time.monotonic() + 1.0
    data = []
    while time.monotonic() < deadline and len(data) < 10:
        data += [m.data for m in reader.feed(port.read(max(1, port.in_waiting))) if m.data]
    assert set(data[-1]) == {'packet_counter', 'euler_angles', 'free_acceleration', 'delta_q_xyzw'}
    assert data[-1]['euler_angles'] == pytest.approx((0, 0, 0))  # still_reading: level, east
    assert data[-1]['free_acceleration'] == pytest.approx((0, 0, 9.81 - 9.80665))
    assert data[-1]['delta_q_xyzw'] == pytest.approx((0, 0, 0, 1))
    assert device.rate_hz == 50


def test_unplug_closes_the_port_and_replug_powers_up_again(link):
    device, port, _reader, source = link
    assert source.reanchors == 1
    device.unplug()
    with pytest.raises(serial.SerialException):
        for _ in range(50):
            port.read(100)
    device.replug()
    assert source.reanchors == 2  # the source learns that the device clock restarted
    again = serial.Serial(device.port, 921600, timeout=0.05)
    reader = XbusReader()
    data = []
    try:
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and not data:
            data = [m.data for m in reader.feed(again.read(max(1, again.in_waiting))) if m.data]
    finally:
        again.close()
    assert data[0]['packet_counter'] < 400  # counting from zero again: it powered up afresh
