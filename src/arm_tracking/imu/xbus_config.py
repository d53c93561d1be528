"""The output configuration the driver asks for, and the baud rate that can carry it.

Bytes per second = sum over items of rate * (3-byte item header + data) + packets per second *
5 framing bytes (FA BID MID LEN CS); a UART byte is 10 bits (8N1). The
smallest standard Xsens baud rate with 10 % headroom is chosen: 400 Hz of quaternion,
acceleration, rate of turn, status and time needs 460800.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from arm_tracking.imu.mtdata2_types import FIXED_TYPES, REAL_TYPES
from arm_tracking.imu.xbus_ids import (
    DEFAULT_MAX_RATE_HZ,
    MAX_RATE_HZ,
    PRECISION_MASK,
    PRECISION_SIZE,
    RATE_MAX,
    SUPPORTED_BAUDS,
    TYPE_MASK,
    Precision,
    Xdi,
)
from arm_tracking.imu.xbus_messages import OutputSetting

FRAME_OVERHEAD_BYTES = 5  # preamble, bus id, message id, length, checksum
BITS_PER_BYTE = 10  # 8N1: start + 8 data + stop
BAUD_HEADROOM = 1.1


def item_size(xdi: int) -> int:
    """Data bytes of one item of ``xdi`` (ValueError for variable-size or unknown ids)."""
    t = xdi & TYPE_MASK
    if t in REAL_TYPES:
        return REAL_TYPES[t].count * PRECISION_SIZE[xdi & PRECISION_MASK]
    if t in FIXED_TYPES:
        return struct.calcsize('>' + FIXED_TYPES[t].struct_code)
    raise ValueError(f'data identifier 0x{xdi:04X} has no fixed size')


def max_rate_hz(xdi: int) -> int:
    return MAX_RATE_HZ.get(xdi & TYPE_MASK, DEFAULT_MAX_RATE_HZ)


def packet_rate_hz(settings: Sequence[OutputSetting]) -> float:
    """Packets per second: the highest explicit rate (all-'max' configurations: 400 Hz)."""
    rates = [s.rate_hz for s in settings if s.rate_hz != RATE_MAX]
    return float(max(rates)) if rates else float(DEFAULT_MAX_RATE_HZ)


def bytes_per_second(settings: Sequence[OutputSetting]) -> float:
    packets = packet_rate_hz(settings)
    total = packets * FRAME_OVERHEAD_BYTES
    for s in settings:
        rate = packets if s.rate_hz == RATE_MAX else s.rate_hz
        total += rate * (3 + item_size(s.xdi))
    return total


def required_baud(settings: Sequence[OutputSetting]) -> int:
    """Smallest supported baud rate that carries ``settings`` with headroom."""
    need = bytes_per_second(settings) * BITS_PER_BYTE * BAUD_HEADROOM
    for baud in SUPPORTED_BAUDS:
        if baud >= need:
            return baud
    raise ValueError(
        f'output configuration needs {need:.0f} bit/s, more than the fastest '
        f'{SUPPORTED_BAUDS[-1]} bit/s; lower the rate or drop items'
    )


def driver_output_configuration(
    rate_hz: int, with_magnetic_field: bool = True, precision: int = Precision.FLOAT32
) -> list[OutputSetting]:
    """Quaternion, acceleration, rate of turn (+ magnetic field at <= 100 Hz), packet counter,
    sample time fine and status word, ENU, at ``rate_hz`` (a divisor-friendly rate <= 400)."""
    if not 1 <= rate_hz <= DEFAULT_MAX_RATE_HZ:
        raise ValueError(f'rate {rate_hz} Hz outside 1..{DEFAULT_MAX_RATE_HZ} Hz')
    settings = [
        OutputSetting(Xdi.PACKET_COUNTER, RATE_MAX),
        OutputSetting(Xdi.SAMPLE_TIME_FINE, RATE_MAX),
        OutputSetting(Xdi.QUATERNION | precision, rate_hz),
        OutputSetting(Xdi.ACCELERATION | precision, rate_hz),
        OutputSetting(Xdi.RATE_OF_TURN | precision, rate_hz),
        OutputSetting(Xdi.STATUS_WORD, RATE_MAX),
    ]
    if with_magnetic_field:
        mag_rate = min(rate_hz, max_rate_hz(Xdi.MAGNETIC_FIELD))
        while rate_hz % mag_rate:  # mag packets must fall on the packet grid
            mag_rate -= 1
        settings.append(OutputSetting(Xdi.MAGNETIC_FIELD | precision, mag_rate))
    return settings
