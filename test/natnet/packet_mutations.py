"""Damaged NatNet packets for the fuzz tests: payload bytes or a count overwritten, with the
header byte count fixed afterwards so the decoders go past the header check."""

from __future__ import annotations

import struct
from collections.abc import Iterable


def with_true_length(data: bytes | bytearray) -> bytes:
    out = bytearray(data)
    if len(out) >= 4:
        out[2:4] = struct.pack('<H', (len(out) - 4) & 0xFFFF)
    return bytes(out)


def with_bytes(data: bytes, edits: Iterable[tuple[int, int]]) -> bytes:
    """``data`` with payload byte ``4 + pos % payload length`` set to ``value`` per edit."""
    out = bytearray(data)
    for pos, value in edits:
        out[4 + pos % (len(out) - 4)] = value
    return with_true_length(out)


def with_count(data: bytes, pos: int, count: int) -> bytes:
    """``data`` with a little-endian int32 ``count`` written at payload offset ``pos``."""
    out = bytearray(data)
    at = 4 + pos % max(1, len(out) - 8)
    out[at : at + 4] = struct.pack('<i', count)
    return with_true_length(out)
