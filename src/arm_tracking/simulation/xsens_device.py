"""A simulated Xsens MTi-G-700 on a real pseudo-terminal, speaking Xbus like the real device.

Behaviour modelled (MT Low-Level Communication Protocol):
- power-up (``start``, ``replug``, ``Reset``): sends WakeUp and waits ``wakeup_window_s`` for
  WakeUpAck (then stays in config mode); otherwise starts measuring with the stored
  configuration. The first ``ignore_config_after_power_up`` GoToConfig commands after each
  power-up are ignored, as real devices do right after a re-plug.
- config mode answers ReqDID, ReqProductCode, ReqFWRev, Set/ReqOutputConfiguration (rates are
  checked against the device's per-type maxima), SetBaudrate (effective after Reset, stored),
  SetOptionFlags, GoToMeasurement; unknown messages get Error 0x04.
- measurement mode streams MTData2 built from ``source(t_s)`` (t_s = device time since power-up;
  orientation outputs, free acceleration, delta-q and delta-v are derived from the reading)
  with packet counter and sample time fine (10 kHz ticks, daily wrap); only GoToConfig and Reset
  are accepted. If the output does not fit the baud rate, packets are dropped by a byte budget
  and Error 0x29 (data overflow) is sent once a second, like an MTi behind a slow UART.

Extra knobs for tests: ``corruption_rate`` (per byte, frames only), ``clock_drift_ppm``,
``start_sample_time_fine`` (to test the daily wrap), ``unplug()`` / ``replug()``.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from arm_tracking.imu.mtdata2_encode import encode_mtdata2
from arm_tracking.imu.mtdata2_types import FIXED_TYPES, REAL_TYPES
from arm_tracking.imu.xbus_config import (
    BITS_PER_BYTE,
    driver_output_configuration,
    max_rate_hz,
    packet_rate_hz,
)
from arm_tracking.imu.xbus_frame import encode_frame
from arm_tracking.imu.xbus_ids import (
    BAUD_CODES,
    MAGNETIC_FIELD_AU_TESLA,
    RATE_MAX,
    SAMPLE_TIME_FINE_HZ,
    SAMPLE_TIME_FINE_WRAP,
    TYPE_MASK,
    ErrorCode,
    Mid,
    Xdi,
    baud_code,
)
from arm_tracking.imu.xbus_messages import (
    FirmwareRevision,
    OutputSetting,
    decode_output_configuration,
    encode_firmware_revision,
    encode_output_configuration,
)
from arm_tracking.imu.xbus_reader import XbusReader
from arm_tracking.simulation.imu_reading import ImuReading
from arm_tracking.simulation.serial_device import ImuSource, SimulatedSerialDevice

__all__ = ['ImuReading', 'SimulatedXsens']

STANDARD_GRAVITY = 9.80665
_CONFIG = 'config'
_MEASUREMENT = 'measurement'
_WAITING_WAKEUP_ACK = 'wakeup'


class SimulatedXsens(SimulatedSerialDevice):
    """``SimulatedXsens(source, rate_hz=400.0)``; ``.port`` is the path the driver opens."""

    def __init__(
        self,
        source: ImuSource | None = None,
        rate_hz: float = 400.0,
        *,
        device_id: int = 0x077002A1,
        product_code: str = 'MTi-G-700-2A8G4',
        firmware: FirmwareRevision = FirmwareRevision(1, 8, 2, 38, 82012),  # noqa: B008
        baud: int = 921600,
        stored_configuration: Sequence[OutputSetting] | None = None,
        ignore_config_after_power_up: int = 1,
        wakeup_window_s: float = 0.5,
        start_sample_time_fine: int = 0,
        status_word: int = 0x00000003,  # self-test ok, filter valid
        corruption_rate: float = 0.0,
        clock_drift_ppm: float = 0.0,
        seed: int = 0,
        magnetic_field_au_tesla: float = MAGNETIC_FIELD_AU_TESLA,
    ) -> None:
        super().__init__(
            source,
            rate_hz,
            name='ttyXSENS',
            corruption_rate=corruption_rate,
            clock_drift_ppm=clock_drift_ppm,
            seed=seed,
        )
        baud_code(baud)  # validates
        self.device_id = device_id
        self.product_code = product_code
        self.firmware = firmware
        self.baud = baud  # in use since the last power-up
        self.stored_baud = baud  # takes effect at the next power-up
        self.configuration: list[OutputSetting] = list(
            stored_configuration
            if stored_configuration is not None
            else driver_output_configuration(int(rate_hz))
        )
        self.option_flags = 0
        self.ignore_config_after_power_up = ignore_config_after_power_up
        self.wakeup_window_s = wakeup_window_s
        self.start_sample_time_fine = start_sample_time_fine
        self.status_word = status_word
        self.magnetic_field_au_tesla = magnetic_field_au_tesla
        self.mode = _MEASUREMENT
        self.received: list[int] = []  # message ids the host sent, in order (for tests)
        self._reader = XbusReader()
        self._ignored_config = 0
        self._wakeup_deadline = 0.0
        self._byte_budget = 0.0
        self._budget_time = 0.0
        self._last_overflow_error = 0.0
        self._packet_counter = 0
        self._apply_configuration()

    # --- power-up and modes -----------------------------------------------------------------

    def on_power_up(self) -> None:
        self.baud = self.stored_baud
        self._ignored_config = 0
        self._packet_counter = 0
        self._reader = XbusReader()
        self.mode = _WAITING_WAKEUP_ACK
        self.streaming = False
        self._wakeup_deadline = time.monotonic() + self.wakeup_window_s
        self.send(encode_frame(Mid.WAKE_UP))

    def idle(self, host_now_s: float) -> None:
        if self.mode == _WAITING_WAKEUP_ACK and host_now_s >= self._wakeup_deadline:
            self._enter_measurement()

    def _enter_measurement(self) -> None:
        self.mode = _MEASUREMENT
        self.streaming = True
        self._byte_budget = self.baud / BITS_PER_BYTE * 0.02
        self._budget_time = -1.0  # set by the first sample
        self._last_overflow_error = -1e9

    def _enter_config(self) -> None:
        self.mode = _CONFIG
        self.streaming = False

    # --- commands ---------------------------------------------------------------------------

    def handle_input(self, data: bytes) -> None:
        for message in self._reader.feed(data):
            self.received.append(message.mid)
            self._handle(message.mid, message.payload)

    def _reply(self, mid: int, payload: bytes = b'') -> None:
        self.send(encode_frame(mid, payload))

    def _error(self, code: int) -> None:
        self._reply(Mid.ERROR, bytes((code,)))

    def _handle(self, mid: int, payload: bytes) -> None:
        if mid == Mid.WAKE_UP_ACK:
            if self.mode == _WAITING_WAKEUP_ACK:
                self._enter_config()
            return
        if mid == Mid.GO_TO_CONFIG:
            if self._ignored_config < self.ignore_config_after_power_up:
                self._ignored_config += 1
                return
            self._enter_config()
            self._reply(Mid.GO_TO_CONFIG_ACK)
            return
        if mid == Mid.RESET:
            self._reply(Mid.RESET_ACK)
            self._reboot()
            return
        if self.mode != _CONFIG:
            return  # a measuring MTi ignores configuration requests
        handlers: dict[int, Callable[[bytes], None]] = {
            Mid.REQ_DID: lambda p: self._reply(Mid.DEVICE_ID, struct.pack('>I', self.device_id)),
            Mid.REQ_PRODUCT_CODE: lambda p: self._reply(
                Mid.PRODUCT_CODE, self.product_code.encode('ascii')
            ),
            Mid.REQ_FW_REV: lambda p: self._reply(
                Mid.FIRMWARE_REV, encode_firmware_revision(self.firmware)
            ),
            Mid.SET_OUTPUT_CONFIGURATION: self._set_output_configuration,
            Mid.SET_BAUDRATE: self._set_baudrate,
            Mid.SET_OPTION_FLAGS: self._set_option_flags,
            Mid.GO_TO_MEASUREMENT: self._go_to_measurement,
        }
        handler = handlers.get(mid)
        if handler is None:
            self._error(ErrorCode.INVALID_MESSAGE)
        else:
            handler(payload)

    def _reboot(self) -> None:
        self.restart_clock()
        self.on_power_up()

    def _go_to_measurement(self, _payload: bytes) -> None:
        self._reply(Mid.GO_TO_MEASUREMENT_ACK)
        self._enter_measurement()

    def _set_output_configuration(self, payload: bytes) -> None:
        if not payload:
            self._reply(
                Mid.SET_OUTPUT_CONFIGURATION_ACK, encode_output_configuration(self.configuration)
            )
            return
        try:
            settings = decode_output_configuration(payload)
        except ValueError:
            self._error(ErrorCode.INVALID_PARAMETER)
            return
        for s in settings:
            t = s.xdi & TYPE_MASK
            known = t in REAL_TYPES or t in FIXED_TYPES
            rate_ok = s.rate_hz == RATE_MAX or 1 <= s.rate_hz <= max_rate_hz(s.xdi)
            if not known or not rate_ok:
                self._error(ErrorCode.INVALID_PARAMETER)
                return
        self.configuration = settings
        self._apply_configuration()
        self._reply(Mid.SET_OUTPUT_CONFIGURATION_ACK, encode_output_configuration(settings))

    def _set_baudrate(self, payload: bytes) -> None:
        if not payload:
            self._reply(Mid.SET_BAUDRATE_ACK, bytes((baud_code(self.baud),)))
            return
        if payload[0] not in BAUD_CODES:
            self._error(ErrorCode.INVALID_BAUDRATE)
            return
        self.stored_baud = BAUD_CODES[payload[0]]
        self._reply(Mid.SET_BAUDRATE_ACK)

    def _set_option_flags(self, payload: bytes) -> None:
        if len(payload) != 8:
            self._error(ErrorCode.INVALID_PARAMETER)
            return
        set_flags, clear_flags = struct.unpack('>II', payload)
        self.option_flags = (self.option_flags | set_flags) & ~clear_flags
        self._reply(Mid.SET_OPTION_FLAGS_ACK, struct.pack('>I', self.option_flags))

    # --- measurement ------------------------------------------------------------------------

    def _apply_configuration(self) -> None:
        self.rate_hz = packet_rate_hz(self.configuration)
        self._divisors = [
            (s.xdi, 1 if s.rate_hz == RATE_MAX else max(1, round(self.rate_hz / s.rate_hz)))
            for s in self.configuration
        ]

    def _value(self, xdi: int, reading: ImuReading, device_time_s: float) -> Any:
        t = xdi & TYPE_MASK
        if t == Xdi.PACKET_COUNTER:
            return self._packet_counter & 0xFFFF
        if t == Xdi.SAMPLE_TIME_FINE:
            ticks = round(device_time_s * SAMPLE_TIME_FINE_HZ)
            return (self.start_sample_time_fine + ticks) % SAMPLE_TIME_FINE_WRAP
        if t == Xdi.SAMPLE_TIME_COARSE:
            return int(device_time_s)
        if t == Xdi.STATUS_WORD:
            return self.status_word
        if t == Xdi.STATUS_BYTE:
            return self.status_word & 0xFF
        if t == Xdi.QUATERNION:
            return [float(v) for v in reading.orientation_xyzw]
        if t in (Xdi.ACCELERATION, Xdi.ACCELERATION_HR):
            return [float(v) for v in reading.acceleration_m_s2]
        if t in (Xdi.RATE_OF_TURN, Xdi.RATE_OF_TURN_HR):
            return [float(v) for v in reading.rate_of_turn_rad_s]
        if t == Xdi.MAGNETIC_FIELD:
            if reading.magnetic_field_tesla is None:
                return None
            return [float(v) / self.magnetic_field_au_tesla for v in reading.magnetic_field_tesla]
        if t in (Xdi.EULER_ANGLES, Xdi.ROTATION_MATRIX, Xdi.FREE_ACCELERATION):
            rotation = Rotation.from_quat(reading.orientation_xyzw)  # sensor -> ENU
            if t == Xdi.EULER_ANGLES:
                yaw, pitch, roll = rotation.as_euler('ZYX', degrees=True)
                return [float(roll), float(pitch), float(yaw)]
            if t == Xdi.ROTATION_MATRIX:
                return rotation.as_matrix().tolist()
            world = rotation.apply(reading.acceleration_m_s2)
            return [float(world[0]), float(world[1]), float(world[2]) - STANDARD_GRAVITY]
        dt = 1.0 / self.rate_hz
        if t == Xdi.DELTA_Q:  # rotation during one sample period (strapdown integration)
            return Rotation.from_rotvec(np.asarray(reading.rate_of_turn_rad_s) * dt).as_quat()
        if t == Xdi.DELTA_V:
            return [float(v) * dt for v in reading.acceleration_m_s2]
        if t == Xdi.TEMPERATURE:
            return 25.0
        return None  # other items (GNSS, pressure, raw counts) are not simulated

    def encode_sample(self, sequence: int, device_time_s: float) -> tuple[bytes, int] | None:
        counter = self._packet_counter & 0xFFFF
        frame = self._mtdata2_frame(sequence, device_time_s)
        if not self._fits_baud(len(frame), device_time_s):
            return None
        return frame, counter

    def record(self, seconds: float) -> bytes:
        """The byte stream the device would send in ``seconds`` of measurement with its
        current configuration, as a capture (no UART limit, no corruption): for benchmarks."""
        self._packet_counter = 0
        n = round(seconds * self.rate_hz)
        return b''.join(self._mtdata2_frame(k, k / self.rate_hz) for k in range(n))

    def _mtdata2_frame(self, sequence: int, device_time_s: float) -> bytes:
        reading = self.source(device_time_s)
        items = []
        for xdi, divisor in self._divisors:
            if sequence % divisor:
                continue
            value = self._value(xdi, reading, device_time_s)
            if value is not None:
                items.append((xdi, value))
        self._packet_counter += 1
        return encode_frame(Mid.MT_DATA2, encode_mtdata2(items))

    def _fits_baud(self, frame_bytes: int, device_time_s: float) -> bool:
        """A token bucket of UART bytes on the device clock (deterministic whatever the host
        load): frames that do not fit are lost and Error 0x29 (data overflow) is sent."""
        capacity = self.baud / BITS_PER_BYTE
        if self._budget_time < 0.0:
            self._budget_time = device_time_s
        elapsed = max(0.0, device_time_s - self._budget_time)
        self._byte_budget = min(capacity * 0.02, self._byte_budget + elapsed * capacity)
        self._budget_time = device_time_s
        if self._byte_budget >= frame_bytes:
            self._byte_budget -= frame_bytes
            return True
        self.dropped_samples += 1
        if device_time_s - self._last_overflow_error >= 1.0:
            self._last_overflow_error = device_time_s
            self._error(ErrorCode.DATA_OVERFLOW)
        return False
