"""Real Xsens recordings (einride/xsens-go test data) decode to their upstream golden values in
all four number formats, with zero checksum errors."""

from __future__ import annotations

import math

import pytest

from arm_tracking.imu.xbus_frame import decode_frame
from arm_tracking.imu.xbus_ids import RATE_MAX, Mid
from arm_tracking.imu.xbus_messages import decode_output_configuration
from arm_tracking.imu.xbus_reader import XbusReader
from imu.xsens_golden import PVT_KEYS, read_output_golden, read_outputconfig_golden

FOLDERS = {'1': 'Float32', '2': 'FP1220', '3': 'FP1632', '4': 'Float64'}
VECTOR_KEYS = {
    'Acceleration': 'acceleration',
    'DeltaV': 'delta_v',
    'RateOfTurn': 'rate_of_turn',
    'EulerAngles': 'euler_angles',
    'VelocityXYZ': 'velocity_xyz',
}


@pytest.fixture(params=sorted(FOLDERS), ids=lambda f: FOLDERS[f])
def folder(request, fixtures_dir):
    return fixtures_dir / 'xsens' / 'einride-xsens-go' / request.param


def close(actual: float, expected_text: str) -> bool:
    # golden values are printed as shortest round-trip decimals of the decoded doubles
    return math.isclose(actual, float(expected_text), rel_tol=1e-12, abs_tol=1e-300)


def check_item(decoded: dict, name: str, fmt: str | None, values: list) -> None:
    by_label = dict(values)
    if name == 'PacketCounter':
        assert decoded['packet_counter'] == int(values[0][1])
    elif name == 'SampleTimeFine':
        assert decoded['sample_time_fine'] == int(values[0][1])
    elif name == 'UTCTime':
        assert decoded['utc_time'].isoformat() == values[0][1]
    elif name == 'StatusWord':
        assert decoded['status_word'] == int(values[0][1], 2)
    elif name == 'StatusByte':
        assert decoded['status_byte'] == int(values[0][1], 2)
    elif name in VECTOR_KEYS:
        got = decoded[VECTOR_KEYS[name]]
        assert len(got) == 3
        for axis, value in zip('XYZ', got, strict=True):
            assert close(value, by_label[axis]), (name, axis, value, by_label[axis])
    elif name == 'DeltaQ':  # golden is w-first (Q0..Q3); ours x, y, z, w
        x, y, z, w = decoded['delta_q_xyzw']
        for label, value in zip(('Q1', 'Q2', 'Q3', 'Q0'), (x, y, z, w), strict=True):
            assert close(value, by_label[label]), (label, value, by_label[label])
    elif name == 'LatLon':
        lat, lon = decoded['lat_lon']
        assert close(lat, by_label['Lat']) and close(lon, by_label['Lon'])
    elif name == 'AltitudeEllipsoid':
        assert close(decoded['altitude_ellipsoid'], values[0][1])
    elif name == 'GNSSPVTData':
        pvt = decoded['gnss_pvt']
        assert {PVT_KEYS[k]: int(v) for k, v in values} == pvt
    else:
        raise AssertionError(f'golden item {name} not covered by this test')


def test_output_bin_decodes_to_golden_values(folder):
    golden = read_output_golden(folder / 'output.golden')
    data = (folder / 'output.bin').read_bytes()
    reader = XbusReader()
    messages = []
    for start in range(0, len(data), 97):  # odd chunking: frames straddle chunk boundaries
        messages += reader.feed(data[start : start + 97])
    assert reader.counters.checksum_errors == 0
    assert reader.counters.skipped_bytes == 0
    assert reader.pending_bytes == 0
    assert len(golden) == 100
    assert [m.mid for m in messages] == [Mid.MT_DATA2] * len(golden)
    for message, packet in zip(messages, golden, strict=True):
        decoded = message.data
        assert decoded is not None
        for name, fmt, values in packet:
            check_item(decoded, name, fmt, values)
        assert 'unknown_ids' not in decoded


def test_messages_golden_lines_are_the_same_frames(folder):
    lines = (folder / 'messages.golden').read_text().split()
    stream = b''.join(bytes.fromhex(line) for line in lines)
    assert stream == (folder / 'output.bin').read_bytes()
    for line in lines:
        frame = decode_frame(bytes.fromhex(line))
        assert frame.mid == Mid.MT_DATA2


def test_output_configuration_matches_golden(folder):
    settings = decode_output_configuration((folder / 'outputconfig.bin').read_bytes())
    expected = read_outputconfig_golden(folder / 'outputconfig.golden')
    assert [(s.xdi, None if s.rate_hz == RATE_MAX else s.rate_hz) for s in settings] == expected
