"""Incremental Xbus stream reader: framing, resynchronisation, MTData2 decoding and counters.

Bytes arrive in chunks cut anywhere. The reader looks for ``FA FF`` (preamble + master bus id),
waits until the announced frame is complete, and checks its checksum. A frame that fails costs
exactly one byte: scanning restarts one byte after its preamble, so a frame that follows a
corrupt one (or starts inside its announced length) is still found. An MTData2 frame whose
checksum passes but whose items do not tile the payload is treated the same way (a checksum
collision inside garbage). Counters: checksum errors, skipped bytes (everything not inside a
valid frame), device Error messages by code, and packet-counter gaps (samples the device
numbered but we never received).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

from arm_tracking.imu.mtdata2_decode import Layout, Mtdata2Decoder
from arm_tracking.imu.xbus_ids import EXTENDED_LENGTH, MAX_EXTENDED_PAYLOAD, Mid

_SYNC = b'\xfa\xff'
_MTDATA2 = int(Mid.MT_DATA2)
_ERROR = int(Mid.ERROR)


class XbusMessage(NamedTuple):
    """One valid frame. ``data`` is the decoded MTData2 dict (None for other messages);
    ``payload`` holds the raw payload (for MTData2 only when the reader keeps payloads)."""

    mid: int
    payload: bytes
    data: dict[str, Any] | None


@dataclass
class XbusCounters:
    messages: int = 0
    mtdata2: int = 0
    checksum_errors: int = 0
    malformed_frames: int = 0
    skipped_bytes: int = 0
    errors_by_code: dict[int, int] = field(default_factory=dict)
    packet_counter_gaps: int = 0  # dropped samples, summed over all gaps
    gap_events: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {
            'messages': self.messages,
            'checksum_errors': self.checksum_errors,
            'malformed_frames': self.malformed_frames,
            'skipped_bytes': self.skipped_bytes,
            'errors_by_code': {f'0x{k:02X}': v for k, v in sorted(self.errors_by_code.items())},
            'dropped_samples': self.packet_counter_gaps,
        }


class XbusReader:
    """Feed bytes, get :class:`XbusMessage`s. Not thread-safe; one reader per stream."""

    def __init__(self, decoder: Mtdata2Decoder | None = None, keep_payload: bool = False) -> None:
        self.decoder = decoder if decoder is not None else Mtdata2Decoder()
        self.counters = XbusCounters()
        self.keep_payload = keep_payload
        self._buf = bytearray()
        self._last_counter: int | None = None
        self._last_layout: Layout | None = None

    @property
    def pending_bytes(self) -> int:
        return len(self._buf)

    def discard_pending(self) -> None:
        """Drop buffered bytes of an unfinished frame (the stream they belonged to ended)."""
        self._buf.clear()

    def reset_sequence(self) -> None:
        """Forget the last packet counter (after a reconnect the numbering restarts)."""
        self._last_counter = None

    def feed(self, data: bytes | bytearray | memoryview) -> list[XbusMessage]:
        """All complete valid messages in the bytes so far; keeps an unfinished frame."""
        buf = self._buf
        buf += data
        n = len(buf)
        pos = 0
        out: list[XbusMessage] = []
        append = out.append
        find = buf.find
        decoder = self.decoder
        keep_payload = self.keep_payload
        last_counter = self._last_counter
        # hot-loop counters live in locals and are written back once per chunk
        skipped = checksum_errors = malformed = messages = mtdata2 = gaps = gap_events = 0
        fast = self._last_layout  # the shape of the previous packet, checked before the cache
        while True:
            start = find(_SYNC, pos)
            if start < 0:
                keep = n - 1 if n and buf[n - 1] == 0xFA else n  # a preamble may end the chunk
                skipped += keep - pos
                pos = keep
                break
            skipped += start - pos
            if start + 4 > n:
                pos = start
                break
            length = buf[start + 3]
            header = 4
            if length == EXTENDED_LENGTH:
                if start + 6 > n:
                    pos = start
                    break
                length = (buf[start + 4] << 8) | buf[start + 5]
                header = 6
                if length > MAX_EXTENDED_PAYLOAD:
                    checksum_errors += 1
                    skipped += 1
                    pos = start + 1
                    continue
            end = start + header + length + 1
            if end > n:
                pos = start
                break
            if sum(buf[start + 1 : end]) & 0xFF:
                checksum_errors += 1
                skipped += 1
                pos = start + 1
                continue
            mid = buf[start + 2]
            offset = start + header
            if mid == _MTDATA2:
                if (
                    fast is not None
                    and fast.length == length
                    and fast.header_struct.unpack_from(buf, offset) == fast.headers
                ):
                    layout = fast
                else:
                    layout = decoder.layout_at(buf, offset, length)
                    if layout.truncated_bytes:
                        malformed += 1
                        skipped += 1
                        pos = start + 1
                        continue
                    fast = layout
                if layout.unknown_xdis:
                    values = decoder.decode_with(layout, buf, offset)
                else:
                    values = layout.build(buf, offset)
                counter = values.get('packet_counter')
                if counter is not None:
                    if last_counter is not None:
                        gap = (counter - last_counter - 1) & 0xFFFF
                        if 0 < gap < 0x8000:
                            gaps += gap
                            gap_events += 1
                    last_counter = counter
                mtdata2 += 1
                append(
                    XbusMessage(mid, bytes(buf[offset : end - 1]) if keep_payload else b'', values)
                )
            else:
                payload = bytes(buf[offset : end - 1])
                if mid == _ERROR and payload:
                    code = payload[0]
                    errors = self.counters.errors_by_code
                    errors[code] = errors.get(code, 0) + 1
                append(XbusMessage(mid, payload, None))
            messages += 1
            pos = end
        del buf[:pos]
        self._last_counter = last_counter
        self._last_layout = fast
        c = self.counters
        c.skipped_bytes += skipped
        c.checksum_errors += checksum_errors
        c.malformed_frames += malformed
        c.messages += messages
        c.mtdata2 += mtdata2
        c.packet_counter_gaps += gaps
        c.gap_events += gap_events
        return out
