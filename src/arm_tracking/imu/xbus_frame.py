"""Xbus frame codec: ``FA BID MID LEN [LENH LENL] DATA CS``.

The checksum byte makes the sum of every byte after the preamble (BID through CS) zero modulo
256. ``LEN = 0xFF`` announces an extended frame whose payload length is the following big-endian
u16 (MT Low-Level Communication Protocol, "Message structure").
"""

from __future__ import annotations

from typing import NamedTuple

from arm_tracking.imu.xbus_ids import (
    BUS_ID_MASTER,
    EXTENDED_LENGTH,
    MAX_EXTENDED_PAYLOAD,
    MAX_STANDARD_PAYLOAD,
    PREAMBLE,
)


class FrameError(ValueError):
    """A byte string that is not one valid Xbus frame (the message says why and where)."""


class Frame(NamedTuple):
    mid: int
    payload: bytes
    bus_id: int = BUS_ID_MASTER


def checksum(body: bytes | bytearray | memoryview) -> int:
    """The checksum byte for ``body`` = BID, MID, LEN(s) and payload."""
    return -sum(body) & 0xFF


def encode_frame(mid: int, payload: bytes = b'', bus_id: int = BUS_ID_MASTER) -> bytes:
    """One complete frame; payloads above 254 bytes use the extended length form."""
    n = len(payload)
    if n > MAX_EXTENDED_PAYLOAD:
        raise FrameError(f'payload of {n} bytes exceeds the Xbus maximum {MAX_EXTENDED_PAYLOAD}')
    if n <= MAX_STANDARD_PAYLOAD:
        head = bytes((bus_id, mid, n))
    else:
        head = bytes((bus_id, mid, EXTENDED_LENGTH, n >> 8, n & 0xFF))
    body = head + payload
    return bytes((PREAMBLE,)) + body + bytes((checksum(body),))


def decode_frame(data: bytes) -> Frame:
    """Decode exactly one frame; FrameError names the problem and its byte offset."""
    if len(data) < 5:
        raise FrameError(f'{len(data)} bytes is shorter than the 5-byte minimum frame')
    if data[0] != PREAMBLE:
        raise FrameError(f'byte 0 is 0x{data[0]:02X}, expected preamble 0xFA')
    header = 3
    n = data[3]
    if n == EXTENDED_LENGTH:
        if len(data) < 7:
            raise FrameError('extended frame shorter than its 7-byte minimum')
        n = (data[4] << 8) | data[5]
        header = 5
    total = 1 + header + n + 1
    if len(data) != total:
        raise FrameError(f'frame announces {n} payload bytes ({total} total), got {len(data)}')
    if sum(data[1:]) & 0xFF:
        raise FrameError(
            f'checksum mismatch at byte {total - 1} (sum 0x{sum(data[1:]) & 0xFF:02X})'
        )
    return Frame(data[2], bytes(data[1 + header : total - 1]), data[1])
