"""MTData2 items: number formats, wire orders, coordinate frames, unknown and truncated items.

Wire bytes here are built by hand with struct (not with our encoder) where the point is the
decoder's reading of the wire; the encoder is then checked as its inverse.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from arm_tracking.imu.mtdata2_decode import Mtdata2Decoder, decode_mtdata2
from arm_tracking.imu.mtdata2_encode import encode_mtdata2
from arm_tracking.imu.xbus_ids import CoordinateSystem, Precision, Xdi

NED, NWU = CoordinateSystem.NED, CoordinateSystem.NWU
# Frame change L -> ENU for vectors (columns: where N, E, D / N, W, U point in ENU)
C_NED = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], float)
C_NWU = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float)


def item(xdi: int, data: bytes) -> bytes:
    return struct.pack('>HB', xdi, len(data)) + data


def test_quaternion_is_w_first_on_the_wire_and_xyzw_out():
    payload = item(Xdi.QUATERNION, struct.pack('>4f', 0.5, 0.1, 0.2, 0.3))
    assert decode_mtdata2(payload)['quaternion_xyzw'] == pytest.approx((0.1, 0.2, 0.3, 0.5))


def test_rotation_matrix_is_column_major_on_the_wire_and_row_major_out():
    payload = item(Xdi.ROTATION_MATRIX, struct.pack('>9f', *range(1, 10)))
    rows = decode_mtdata2(payload)['rotation_matrix']
    assert [list(r) for r in rows] == [[1, 4, 7], [2, 5, 8], [3, 6, 9]]


def test_fixed_point_formats_decode_by_hand_made_bytes():
    fp1220 = struct.pack('>3i', -(3 << 19), 1, 5 << 20)  # -1.5, 2**-20, 5
    fp1632 = b''.join(  # u32 fraction first, then i16 integer part
        struct.pack('>Ih', frac, whole) for whole, frac in ((-2, 1 << 31), (0, 1), (7, 0))
    )
    a = decode_mtdata2(item(Xdi.ACCELERATION | Precision.FP1220, fp1220))['acceleration']
    g = decode_mtdata2(item(Xdi.RATE_OF_TURN | Precision.FP1632, fp1632))['rate_of_turn']
    assert a == (-1.5, 2.0**-20, 5.0)
    assert g == (-1.5, 2.0**-32, 7.0)


@pytest.mark.parametrize('precision', list(Precision))
@given(
    values=st.lists(st.floats(-2000, 2000, allow_nan=False), min_size=3, max_size=3),
)
def test_encoder_is_the_inverse_in_every_precision(precision, values):
    resolution = {0: 2e-4, 1: 2.0**-20, 2: 2.0**-32, 3: 1e-12}[precision]
    payload = encode_mtdata2([(Xdi.FREE_ACCELERATION | precision, values)])
    decoded = decode_mtdata2(payload)['free_acceleration']
    assert np.allclose(decoded, values, rtol=1e-7, atol=resolution)


@pytest.mark.parametrize(('frame', 'C'), [(NED, C_NED), (NWU, C_NWU)])
def test_local_frame_outputs_are_converted_to_enu(frame, C):
    rot = Rotation.from_euler('ZYX', [35.0, -20.0, 10.0], degrees=True)  # S -> L
    w_first = np.roll(rot.as_quat(), 1)
    yaw, pitch, roll = rot.as_euler('ZYX', degrees=True)
    v = np.array([1.0, 2.0, 3.0])
    payload = (
        item(Xdi.QUATERNION | frame | Precision.FLOAT64, struct.pack('>4d', *w_first))
        + item(
            Xdi.ROTATION_MATRIX | frame | Precision.FLOAT64,
            struct.pack('>9d', *rot.as_matrix().T.ravel()),  # column-major
        )
        + item(Xdi.EULER_ANGLES | frame | Precision.FLOAT64, struct.pack('>3d', roll, pitch, yaw))
        + item(Xdi.VELOCITY_XYZ | frame | Precision.FLOAT64, struct.pack('>3d', *v))
        + item(Xdi.ACCELERATION | frame | Precision.FLOAT64, struct.pack('>3d', *v))
    )
    out = decode_mtdata2(payload)
    expected = C @ rot.as_matrix()
    assert np.allclose(Rotation.from_quat(out['quaternion_xyzw']).as_matrix(), expected)
    assert np.allclose(np.array(out['rotation_matrix']), expected)
    r, p, y = out['euler_angles']
    assert np.allclose(Rotation.from_euler('ZYX', [y, p, r], degrees=True).as_matrix(), expected)
    assert np.allclose(out['velocity_xyz'], C @ v)
    assert np.allclose(out['acceleration'], v)  # sensor-frame data are not re-expressed


@pytest.mark.parametrize('frame', [CoordinateSystem.ENU, NED, NWU])
def test_encoder_inverts_frame_conversion(frame):
    q = Rotation.from_euler('xyz', [0.3, -0.2, 1.1]).as_quat()
    rows = Rotation.from_quat(q).as_matrix().tolist()
    payload = encode_mtdata2(
        [
            (Xdi.QUATERNION | frame | Precision.FLOAT64, q),
            (Xdi.ROTATION_MATRIX | frame | Precision.FLOAT64, rows),
            (Xdi.EULER_ANGLES | frame | Precision.FLOAT64, (10.0, 20.0, 30.0)),
        ]
    )
    out = decode_mtdata2(payload)
    assert np.allclose(out['quaternion_xyzw'], q)
    assert np.allclose(out['rotation_matrix'], rows)
    assert np.allclose(out['euler_angles'], (10.0, 20.0, 30.0))


def test_unknown_items_are_skipped_by_size_and_counted():
    decoder = Mtdata2Decoder()
    payload = (
        item(Xdi.PACKET_COUNTER, struct.pack('>H', 7))
        + item(0x7F70, bytes(5))  # not an MTi data identifier
        + item(Xdi.QUATERNION, bytes(10))  # known id, impossible size: skipped too
        + item(Xdi.SAMPLE_TIME_FINE, struct.pack('>I', 1234))
    )
    for _ in range(3):
        out = decoder.decode(payload)
    assert out['packet_counter'] == 7 and out['sample_time_fine'] == 1234
    assert 'quaternion_xyzw' not in out
    assert out['unknown_ids'] == [0x7F70, Xdi.QUATERNION]
    assert decoder.unknown_items == {0x7F70: 3, Xdi.QUATERNION: 3}


def test_truncated_payload_keeps_the_good_items_and_reports_the_rest():
    payload = item(Xdi.PACKET_COUNTER, struct.pack('>H', 9)) + struct.pack('>HB', 0x2010, 16)
    decoder = Mtdata2Decoder()
    out = decoder.decode(payload + bytes(4))
    assert out['packet_counter'] == 9
    assert out['truncated_bytes'] == 7
    assert decoder.truncated_payloads == 1


def test_layouts_are_cached_per_shape_and_do_not_mix_shapes():
    decoder = Mtdata2Decoder()
    a = item(Xdi.PACKET_COUNTER, struct.pack('>H', 1)) + item(Xdi.STATUS_BYTE, b'\x05')
    b = item(Xdi.STATUS_BYTE, b'\x06') + item(Xdi.PACKET_COUNTER, struct.pack('>H', 2))
    assert len(a) == len(b)
    assert decoder.decode(a) == {'packet_counter': 1, 'status_byte': 5}
    assert decoder.decode(b) == {'status_byte': 6, 'packet_counter': 2}
    assert decoder.layout(a) is decoder.layout(a)


def test_utc_time_and_gnss_items():
    utc = struct.pack('>IHBBBBBB', 250_000_000, 2019, 1, 20, 13, 47, 24, 0x37)
    out = decode_mtdata2(item(Xdi.UTC_TIME, utc))
    assert out['utc_time'].isoformat() == '2019-01-20T13:47:24.25Z'
    sat = struct.pack('>IBBBB', 100, 2, 0, 0, 0) + bytes((0, 5, 40, 7, 6, 12, 33, 1))
    sats = decode_mtdata2(item(Xdi.GNSS_SAT_INFO, sat))['gnss_sat_info']
    assert sats['num_svs'] == 2
    assert sats['satellites'][1] == {'gnss_id': 6, 'sv_id': 12, 'cno': 33, 'flags': 1}


def _value_for(xdi_type: int, rng: np.random.Generator):
    from arm_tracking.imu.mtdata2_types import FIXED_TYPES, REAL_TYPES, UtcTime

    if xdi_type in REAL_TYPES:
        real = REAL_TYPES[xdi_type]
        if real.post in ('quaternion', 'delta_q'):
            return tuple(Rotation.random(random_state=int(rng.integers(1 << 30))).as_quat())
        if real.post == 'matrix':
            return Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix().tolist()
        if real.post == 'euler':
            return (float(rng.uniform(-170, 170)), float(rng.uniform(-80, 80)), 30.0)
        values = tuple(float(v) for v in rng.uniform(-100, 100, real.count))
        return values[0] if real.count == 1 else values
    fixed = FIXED_TYPES[xdi_type]
    if xdi_type == Xdi.UTC_TIME:
        return UtcTime(123_400_000, 2024, 2, 29, 23, 59, 58, 7)
    ranges = {'B': 255, 'H': 65535, 'I': 2**32 - 1, 'h': 32767, 'i': 2**31 - 1}
    values = [int(rng.integers(0, ranges[c])) for c in fixed.struct_code]
    if fixed.scalar:
        return values[0]
    return dict(zip(fixed.fields, values, strict=True)) if fixed.fields else tuple(values)


@pytest.mark.parametrize('precision', list(Precision))
def test_every_data_identifier_round_trips(precision):
    from arm_tracking.imu.mtdata2_types import FIXED_TYPES, REAL_TYPES

    rng = np.random.default_rng(int(precision))
    resolution = {0: 1e-4, 1: 2.0**-19, 2: 2.0**-31, 3: 1e-9}[precision]
    items = []
    for xdi_type in sorted(REAL_TYPES) + sorted(FIXED_TYPES):
        xdi = xdi_type | precision if xdi_type in REAL_TYPES else xdi_type
        items.append((xdi, _value_for(xdi_type, rng)))
    chunks = [items[i : i + 8] for i in range(0, len(items), 8)]  # keep payloads < 255 items
    for chunk in chunks:
        decoded = decode_mtdata2(encode_mtdata2(chunk))
        for xdi, value in chunk:
            key = (REAL_TYPES.get(xdi & 0xFFF0) or FIXED_TYPES[xdi & 0xFFF0]).key
            got = decoded[key]
            if isinstance(value, (dict, int)) or key == 'utc_time':
                assert got == value
            elif key in ('quaternion_xyzw', 'delta_q_xyzw'):
                assert abs(np.dot(got, value)) == pytest.approx(1.0, abs=10 * resolution)
            else:
                scale = max(1.0, float(np.max(np.abs(value))))
                assert np.allclose(got, value, rtol=1e-6, atol=resolution * scale * 100), key
