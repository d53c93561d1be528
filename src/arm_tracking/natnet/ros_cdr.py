"""CDR bytes of the two messages the bridge publishes every frame: geometry_msgs/PoseStamped and
tf2_msgs/TFMessage, for rclpy's ``Publisher.publish(bytes)`` (rmw publish_serialized).

Why: filling an rclpy message and letting rclpy convert it costs ~4x more than publishing the
same bytes already serialised (measured with rclpy 9 / Fast DDS); at 360 Hz with several bodies
that is most of the bridge's CPU. The encoding is the ROS 2 default (plain CDR, little-endian,
encapsulation 00 01 00 00): primitives aligned to their size from the start of the payload,
strings as u32 length (NUL included) + bytes + NUL. Tests compare these bytes with
``rclpy.serialization.serialize_message``.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from arm_tracking.natnet.wire import Quat, Vec3

ENCAPSULATION = b'\x00\x01\x00\x00'
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_SEVEN = struct.Struct('<7d')


def _pad(offset: int, alignment: int) -> int:
    return -offset % alignment


def _string(text: str) -> bytes:
    raw = text.encode('utf-8') + b'\0'
    return _U32.pack(len(raw)) + raw


class PoseStampedEncoder:
    """PoseStamped bytes for a fixed ``frame_id``: one ``struct.pack`` per message."""

    def __init__(self, frame_id: str) -> None:
        name = frame_id.encode('utf-8') + b'\0'
        after_name = 8 + 4 + len(name)
        self._struct = struct.Struct(f'<4siII{len(name)}s{_pad(after_name, 8)}x7d')
        self._name = name

    def encode(self, stamp_ns: int, position: Vec3, orientation_xyzw: Quat) -> bytes:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return self._struct.pack(
            ENCAPSULATION, sec, nanosec, len(self._name), self._name, *position, *orientation_xyzw
        )


class TFMessageEncoder:
    """TFMessage bytes for transforms from ``frame_id`` to named children."""

    def __init__(self, frame_id: str) -> None:
        self._parent = _string(frame_id)
        self._children: dict[str, bytes] = {}

    def encode(self, stamp_ns: int, transforms: Sequence[tuple[str, Vec3, Quat]]) -> bytes:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        stamp = _STAMP.pack(sec, nanosec)
        parts = [ENCAPSULATION, _U32.pack(len(transforms))]
        offset = 4  # payload bytes so far (the encapsulation does not count)
        for child, position, orientation in transforms:
            child_bytes = self._children.get(child)
            if child_bytes is None:
                child_bytes = self._children.setdefault(child, _string(child))
            pad = _pad(offset, 4)
            strings = stamp + self._parent
            strings += b'\0' * _pad(offset + pad + len(strings), 4) + child_bytes
            parts.append(b'\0' * pad + strings)
            offset += pad + len(strings)
            pad = _pad(offset, 8)
            parts.append(b'\0' * pad + _SEVEN.pack(*position, *orientation))
            offset += pad + 56
        return b''.join(parts)
