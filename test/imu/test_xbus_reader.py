"""Stream reader: any chunking, garbage, corrupt frames, gaps and device errors."""

from __future__ import annotations

import itertools
import random
import struct

from hypothesis import given, settings
from hypothesis import strategies as st

from arm_tracking.imu.mtdata2_encode import encode_mtdata2
from arm_tracking.imu.xbus_frame import encode_frame
from arm_tracking.imu.xbus_ids import ErrorCode, Mid, Xdi
from arm_tracking.imu.xbus_reader import XbusReader


def data_frame(counter: int, extra: bytes = b'') -> bytes:
    payload = encode_mtdata2(
        [
            (Xdi.PACKET_COUNTER, counter & 0xFFFF),
            (Xdi.SAMPLE_TIME_FINE, 25 * counter),
            (Xdi.QUATERNION, (0.0, 0.0, 0.6, 0.8)),
            (Xdi.ACCELERATION, (0.1, 0.2, 9.8)),
        ]
    )
    return encode_frame(Mid.MT_DATA2, payload + extra)


def counters_of(messages):
    return [m.data['packet_counter'] for m in messages if m.data is not None]


STREAM = b''.join(data_frame(i) for i in range(40))


@settings(max_examples=60)
@given(cuts=st.lists(st.integers(0, len(STREAM)), max_size=30))
def test_any_chunking_gives_the_same_messages(cuts):
    reader = XbusReader()
    messages = []
    bounds = [0, *sorted(cuts), len(STREAM)]
    for a, b in itertools.pairwise(bounds):
        messages += reader.feed(STREAM[a:b])
    assert counters_of(messages) == list(range(40))
    assert reader.counters.checksum_errors == 0
    assert reader.counters.skipped_bytes == 0


def test_garbage_between_frames_is_skipped_and_counted():
    garbage = b'\x00\xfa\x13\xfa\xff\x36\x05junk'  # includes a false preamble
    reader = XbusReader()
    messages = reader.feed(garbage + data_frame(1) + garbage + data_frame(2))
    assert counters_of(messages) == [1, 2]
    assert reader.counters.skipped_bytes == 2 * len(garbage)


def test_a_corrupt_frame_never_costs_the_next_one():
    # a corrupt length byte announcing more than the frame holds swallows the next frame's start
    bad = bytearray(data_frame(1))
    bad[3] = 200
    reader = XbusReader()
    messages = reader.feed(bytes(bad) + data_frame(2) + data_frame(3))
    messages += reader.feed(bytes(300))  # enough bytes to rule the corrupt frame out
    assert counters_of(messages) == [2, 3]
    assert reader.counters.checksum_errors == 1
    assert reader.counters.packet_counter_gaps == 0


def test_random_corruption_loses_only_corrupted_frames():
    rng = random.Random(4)
    stream = bytearray()
    intact = []
    for i in range(500):
        frame = bytearray(data_frame(i))
        if rng.random() < 0.3:
            frame[rng.randrange(len(frame))] ^= rng.randrange(1, 256)
        else:
            intact.append(i)
        stream += frame
    reader = XbusReader()
    got = counters_of(reader.feed(bytes(stream)))
    assert got == intact
    lost = 500 - len(intact)
    # a hit on the preamble or bus id hides the frame (skipped bytes, no checksum error)
    assert 0 < reader.counters.checksum_errors <= lost
    assert reader.counters.skipped_bytes == lost * len(data_frame(0))
    # gaps are only visible between received frames
    assert reader.counters.packet_counter_gaps == intact[-1] - intact[0] + 1 - len(intact)


def test_packet_counter_gaps_count_dropped_samples_across_wrap():
    reader = XbusReader()
    counters = [65533, 65534, 1, 2, 5]  # 65535 and 0 missing, then 3 and 4
    reader.feed(b''.join(data_frame(c) for c in counters))
    assert reader.counters.packet_counter_gaps == 4
    assert reader.counters.gap_events == 2


def test_device_errors_are_counted_by_code_and_other_messages_pass_through():
    reader = XbusReader()
    stream = (
        encode_frame(Mid.ERROR, bytes((ErrorCode.DATA_OVERFLOW,)))
        + encode_frame(Mid.GO_TO_CONFIG_ACK)
        + encode_frame(Mid.ERROR, bytes((ErrorCode.DATA_OVERFLOW,)))
        + encode_frame(Mid.DEVICE_ID, struct.pack('>I', 0x077002A1))
    )
    messages = reader.feed(stream)
    assert [m.mid for m in messages] == [Mid.ERROR, Mid.GO_TO_CONFIG_ACK, Mid.ERROR, Mid.DEVICE_ID]
    assert reader.counters.errors_by_code == {0x29: 2}
    assert messages[3].payload == bytes.fromhex('077002a1')


def test_extended_length_frames_are_read():
    extra = encode_mtdata2([(Xdi.GNSS_SAT_INFO, bytes(8 + 4 * 60))])
    frame = data_frame(7, extra)
    assert frame[3] == 0xFF
    reader = XbusReader()
    messages = reader.feed(frame[:5]) + reader.feed(frame[5:])
    assert counters_of(messages) == [7]
    assert len(messages[0].data['gnss_sat_info']['satellites']) == 60


@settings(max_examples=60)
@given(
    pieces=st.lists(
        st.tuples(st.binary(max_size=40).filter(lambda b: 0xFA not in b), st.booleans()),
        min_size=1,
        max_size=25,
    ),
    chunk=st.integers(1, 200),
)
def test_garbage_of_any_length_between_frames_costs_no_frame(pieces, chunk):
    # garbage without a preamble cannot fake a frame; anything else a checksum must catch
    stream = b''
    expected = []
    for i, (garbage, mtdata) in enumerate(pieces):
        stream += garbage + (data_frame(i) if mtdata else encode_frame(Mid.WAKE_UP))
        expected.append(i if mtdata else 'wakeup')
    reader = XbusReader()
    got = []
    for start in range(0, len(stream), chunk):
        for m in reader.feed(stream[start : start + chunk]):
            got.append(m.data['packet_counter'] if m.data else 'wakeup')
    assert got == expected
    assert reader.counters.skipped_bytes == sum(len(g) for g, _ in pieces)


def test_two_shapes_of_equal_length_alternate_without_mixing():
    a = encode_mtdata2([(Xdi.PACKET_COUNTER, 1), (Xdi.STATUS_BYTE, 5)])
    b = encode_mtdata2([(Xdi.STATUS_BYTE, 6), (Xdi.PACKET_COUNTER, 2)])
    assert len(a) == len(b)
    reader = XbusReader()
    stream = b''.join(encode_frame(Mid.MT_DATA2, p) for p in (a, b, a, b))
    values = [m.data for m in reader.feed(stream)]
    assert (
        values
        == [{'packet_counter': 1, 'status_byte': 5}, {'status_byte': 6, 'packet_counter': 2}] * 2
    )
