"""sensor_msgs/Imu and sensor_msgs/MagneticField serialised directly to CDR bytes.

``Publisher.publish`` accepts serialised bytes; packing the 37 doubles of an Imu with one
precompiled ``struct`` costs a few microseconds where filling a message object and letting
rclpy convert it costs about 50 (bench/xbus.py: the driver's CPU share at 400 Hz). Layout:
XCDR1 little-endian encapsulation (00 01 00 00), then the fields in declaration order, each
aligned to its size relative to the end of the encapsulation header (OMG DDS-XTypes 7.4.1).
Checked against rclpy's own serialiser in test/nodes/test_imu_cdr.py.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

_ENCAPSULATION = b'\x00\x01\x00\x00'
_IDENTITY = (0.0, 0.0, 0.0, 1.0)
_ZERO3 = (0.0, 0.0, 0.0)


def _header_tail(frame_id: str) -> tuple[bytes, int]:
    """Bytes after the stamp (frame_id string + padding to 8) and the number of pad bytes."""
    text = frame_id.encode('utf-8') + b'\x00'
    body = struct.pack('<I', len(text)) + text
    end = 8 + len(body)  # stamp is 8 bytes
    pad = -end % 8
    return body + bytes(pad), pad


class ImuCdr:
    """Packs one frame id's Imu messages: ``pack(stamp_ns, q, gyro, acc) -> bytes``."""

    def __init__(
        self,
        frame_id: str,
        orientation_covariance: Sequence[float],
        angular_velocity_covariance: Sequence[float],
        linear_acceleration_covariance: Sequence[float],
    ) -> None:
        tail, _ = _header_tail(frame_id)
        self._prefix_struct = struct.Struct(f'<4siI{len(tail)}s37d')
        self._tail = tail
        self._ocov = tuple(float(v) for v in orientation_covariance)
        self._gcov = tuple(float(v) for v in angular_velocity_covariance)
        self._acov = tuple(float(v) for v in linear_acceleration_covariance)

    def pack(
        self,
        stamp_ns: int,
        orientation_xyzw: Sequence[float] | None,
        angular_velocity: Sequence[float] | None,
        linear_acceleration: Sequence[float] | None,
    ) -> bytes:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return self._prefix_struct.pack(
            _ENCAPSULATION,
            sec,
            nanosec,
            self._tail,
            *(orientation_xyzw if orientation_xyzw is not None else _IDENTITY),
            *self._ocov,
            *(angular_velocity if angular_velocity is not None else _ZERO3),
            *self._gcov,
            *(linear_acceleration if linear_acceleration is not None else _ZERO3),
            *self._acov,
        )


class MagneticFieldCdr:
    """Packs sensor_msgs/MagneticField: ``pack(stamp_ns, field_tesla) -> bytes``."""

    def __init__(self, frame_id: str, covariance: Sequence[float]) -> None:
        tail, _ = _header_tail(frame_id)
        self._struct = struct.Struct(f'<4siI{len(tail)}s12d')
        self._tail = tail
        self._cov = tuple(float(v) for v in covariance)

    def pack(self, stamp_ns: int, field_tesla: Sequence[float]) -> bytes:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return self._struct.pack(
            _ENCAPSULATION, sec, nanosec, self._tail, *field_tesla, *self._cov
        )
