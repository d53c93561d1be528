"""Payloads of the Xbus configuration messages: builders for commands, decoders for answers.

Covers what the driver and the simulated device exchange (MT Low-Level Communication Protocol):
wake-up, GoToConfig / GoToMeasurement, Reset, device id, product code, firmware revision,
output configuration, baud rate, option flags and Error.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from arm_tracking.imu.mtdata2_types import FIXED_TYPES, REAL_TYPES, VARIABLE_KEYS
from arm_tracking.imu.xbus_frame import encode_frame
from arm_tracking.imu.xbus_ids import (
    BAUD_CODES,
    COORDINATE_MASK,
    PRECISION_MASK,
    RATE_MAX,
    TYPE_MASK,
    CoordinateSystem,
    Mid,
    Precision,
    baud_code,
    error_text,
    mid_name,
)


@dataclass(frozen=True)
class OutputSetting:
    """One output-configuration entry: full data identifier and rate (0xFFFF = every packet)."""

    xdi: int
    rate_hz: int

    def describe(self) -> str:
        t = self.xdi & TYPE_MASK
        key = (
            REAL_TYPES[t].key
            if t in REAL_TYPES
            else FIXED_TYPES[t].key
            if t in FIXED_TYPES
            else VARIABLE_KEYS.get(t, f'0x{self.xdi:04X}')
        )
        if t in REAL_TYPES:
            key += f'({Precision(self.xdi & PRECISION_MASK).name}'
            frame = self.xdi & COORDINATE_MASK
            key += f',{CoordinateSystem(frame).name})' if frame in (4, 8) else ')'
        rate = 'max' if self.rate_hz == RATE_MAX else f'{self.rate_hz} Hz'
        return f'{key} @ {rate}'


def encode_output_configuration(settings: Iterable[OutputSetting]) -> bytes:
    return b''.join(struct.pack('>HH', s.xdi, s.rate_hz) for s in settings)


def decode_output_configuration(payload: bytes) -> list[OutputSetting]:
    if len(payload) % 4:
        raise ValueError(f'output configuration of {len(payload)} bytes is not a multiple of 4')
    return [
        OutputSetting(*struct.unpack_from('>HH', payload, i)) for i in range(0, len(payload), 4)
    ]


@dataclass(frozen=True)
class FirmwareRevision:
    major: int
    minor: int
    revision: int
    build: int | None = None
    scm_revision: int | None = None

    def __str__(self) -> str:
        text = f'{self.major}.{self.minor}.{self.revision}'
        if self.build is not None:
            text += f' build {self.build}'
        if self.scm_revision is not None:
            text += f' rev {self.scm_revision}'
        return text


def decode_firmware_revision(payload: bytes) -> FirmwareRevision:
    if len(payload) < 3:
        raise ValueError(f'FirmwareRev payload of {len(payload)} bytes, expected at least 3')
    build = scm = None
    if len(payload) >= 11:
        build, scm = struct.unpack_from('>II', payload, 3)
    return FirmwareRevision(payload[0], payload[1], payload[2], build, scm)


def encode_firmware_revision(rev: FirmwareRevision) -> bytes:
    out = bytes((rev.major, rev.minor, rev.revision))
    if rev.build is not None:
        out += struct.pack('>II', rev.build, rev.scm_revision or 0)
    return out


def decode_device_id(payload: bytes) -> str:
    """Device id as the 8 hex digits printed on the label (4-byte ids; 8-byte ids in full)."""
    if len(payload) not in (4, 8):
        raise ValueError(f'DeviceID payload of {len(payload)} bytes, expected 4 or 8')
    return payload.hex().upper()


def decode_product_code(payload: bytes) -> str:
    return payload.split(b'\0', 1)[0].decode('ascii', errors='replace').strip()


def decode_baudrate(payload: bytes) -> int | None:
    """Bits/s of a SetBaudrate(Ack) payload; None when it carries no code."""
    if not payload:
        return None
    return BAUD_CODES.get(payload[0])


# --- commands (complete frames) -------------------------------------------------------------


def cmd(mid: int, payload: bytes = b'') -> bytes:
    return encode_frame(mid, payload)


def cmd_set_output_configuration(settings: Sequence[OutputSetting]) -> bytes:
    return encode_frame(Mid.SET_OUTPUT_CONFIGURATION, encode_output_configuration(settings))


def cmd_set_baudrate(baud: int) -> bytes:
    return encode_frame(Mid.SET_BAUDRATE, bytes((baud_code(baud),)))


def cmd_set_option_flags(set_flags: int, clear_flags: int) -> bytes:
    return encode_frame(Mid.SET_OPTION_FLAGS, struct.pack('>II', set_flags, clear_flags))


# --- decoding any non-MTData2 message to a JSON-ready dict ----------------------------------


def describe_message(mid: int, payload: bytes) -> dict[str, Any]:
    """``{"mid", "message", ...}`` for a configuration / status message (not MTData2)."""
    out: dict[str, Any] = {'mid': mid, 'message': mid_name(mid)}
    try:
        if mid == Mid.ERROR and payload:
            out['code'] = payload[0]
            out['text'] = error_text(payload[0])
        elif mid == Mid.DEVICE_ID:
            out['device_id'] = decode_device_id(payload)
        elif mid == Mid.PRODUCT_CODE:
            out['product_code'] = decode_product_code(payload)
        elif mid == Mid.FIRMWARE_REV:
            out['firmware'] = str(decode_firmware_revision(payload))
        elif mid in (Mid.SET_OUTPUT_CONFIGURATION, Mid.SET_OUTPUT_CONFIGURATION_ACK) and payload:
            out['output_configuration'] = [
                {'xdi': s.xdi, 'rate_hz': s.rate_hz, 'description': s.describe()}
                for s in decode_output_configuration(payload)
            ]
        elif mid in (Mid.SET_BAUDRATE, Mid.SET_BAUDRATE_ACK) and payload:
            out['baudrate'] = decode_baudrate(payload)
        elif mid in (Mid.SET_OPTION_FLAGS, Mid.SET_OPTION_FLAGS_ACK) and len(payload) == 8:
            out['set_flags'], out['clear_flags'] = struct.unpack('>II', payload)
        elif payload:
            out['payload'] = payload.hex()
    except ValueError as exc:
        out['payload'] = payload.hex()
        out['decode_error'] = str(exc)
    return out
