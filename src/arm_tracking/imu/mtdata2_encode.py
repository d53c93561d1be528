"""MTData2 payload encoding: the inverse of :mod:`mtdata2_decode` (simulator and tests).

Values go in with the decoder's conventions (quaternions x, y, z, w; matrices row-major; ENU) and
leave in the wire's (w first, column-major, the frame chosen by the identifier's coordinate
bits, the number format chosen by its precision bits).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from arm_tracking.imu.enu import (
    euler_from_enu,
    matrix_from_enu,
    quaternion_from_enu,
    vector_from_enu,
)
from arm_tracking.imu.mtdata2_types import (
    FIXED_TYPES,
    POST_DELTA_Q,
    POST_EULER,
    POST_FRAME_VECTOR,
    POST_MATRIX,
    POST_QUATERNION,
    POST_SCALAR,
    REAL_TYPES,
    VARIABLE_KEYS,
)
from arm_tracking.imu.xbus_ids import COORDINATE_MASK, PRECISION_MASK, TYPE_MASK, Precision

_FP1220_ONE = 1 << 20
_FP1632_ONE = 1 << 32


def _wire_reals(post: str, value: Any, frame: int) -> list[float]:
    """Semantic value -> the real numbers in wire order."""
    if post == POST_SCALAR:
        return [float(value)]
    if post == POST_QUATERNION:
        x, y, z, w = quaternion_from_enu(value, frame)
        return [w, x, y, z]
    if post == POST_DELTA_Q:
        x, y, z, w = value
        return [w, x, y, z]
    if post == POST_MATRIX:
        rows = matrix_from_enu(value, frame)
        return [rows[r][c] for c in range(3) for r in range(3)]  # column-major
    if post == POST_EULER:
        return list(euler_from_enu(value, frame))
    if post == POST_FRAME_VECTOR:
        return list(vector_from_enu(value, frame))
    return [float(v) for v in value]


def _fixed_point(value: float, one: int, bits: int) -> int:
    raw = round(value * one)
    lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    if not lo <= raw <= hi:
        raise ValueError(f'{value} does not fit the fixed-point format')
    return raw


def encode_reals(reals: Sequence[float], precision: int) -> bytes:
    n = len(reals)
    if precision == Precision.FLOAT32:
        return struct.pack(f'>{n}f', *reals)
    if precision == Precision.FLOAT64:
        return struct.pack(f'>{n}d', *reals)
    if precision == Precision.FP1220:
        return struct.pack(f'>{n}i', *(_fixed_point(v, _FP1220_ONE, 32) for v in reals))
    out = bytearray()
    for v in reals:  # FP16.32: u32 fraction, then i16 integer part (two's complement, 48 bits)
        raw = _fixed_point(v, _FP1632_ONE, 48)
        out += struct.pack('>Ih', raw & 0xFFFFFFFF, raw >> 32)
    return bytes(out)


def encode_item_data(xdi: int, value: Any) -> bytes:
    """The data bytes of one item (without its 3-byte header)."""
    xdi_type = xdi & TYPE_MASK
    real = REAL_TYPES.get(xdi_type)
    if real is not None:
        reals = _wire_reals(real.post, value, xdi & COORDINATE_MASK)
        if len(reals) != real.count:
            raise ValueError(f'{real.key} needs {real.count} values, got {len(reals)}')
        return encode_reals(reals, xdi & PRECISION_MASK)
    fixed = FIXED_TYPES.get(xdi_type)
    if fixed is not None:
        if fixed.scalar:
            values: Sequence[Any] = (value,)
        elif isinstance(value, Mapping):
            values = [value[name] for name in fixed.fields]
        else:
            values = tuple(value)
        return struct.pack('>' + fixed.struct_code, *values)
    if xdi_type in VARIABLE_KEYS or isinstance(value, (bytes, bytearray)):
        if isinstance(value, Mapping):
            return bytes.fromhex(str(value['raw']))
        return bytes(value)
    raise ValueError(f'no encoding known for data identifier 0x{xdi:04X}')


def encode_mtdata2(items: Iterable[tuple[int, Any]]) -> bytes:
    """An MTData2 payload from ``(full data identifier, value)`` pairs, in the given order."""
    out = bytearray()
    for xdi, value in items:
        data = encode_item_data(xdi, value)
        if len(data) > 255:
            raise ValueError(f'item 0x{xdi:04X} has {len(data)} bytes, more than 255')
        out += struct.pack('>HB', xdi, len(data))
        out += data
    return bytes(out)
