"""Sample synchronisation (tolerance, single use, skip counts) and the N-pose recorder."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arm_tracking.kinematics import SEGMENTS, CalibrationError
from arm_tracking.kinematics.npose import NposeRecorder
from arm_tracking.kinematics.sync import Sample, SampleSynchronizer

MS = 1_000_000
Q = (0.0, 0.0, 0.0, 1.0)


def feed(sync: SampleSynchronizer, events: list[tuple[str, int]]) -> list:
    out = []
    for segment, stamp in events:
        s = sync.add(segment, Sample(stamp, Q))
        if s is not None:
            out.append(s)
    return out


def test_sets_within_tolerance_are_emitted_with_the_newest_stamp():
    sync = SampleSynchronizer(SEGMENTS, 5 * MS)
    sets = feed(sync, [('upper_arm', 100 * MS), ('forearm', 101 * MS), ('hand', 103 * MS)])
    assert len(sets) == 1
    assert sets[0].stamp_ns == 103 * MS and sets[0].spread_ns == 3 * MS
    assert {s: v.stamp_ns for s, v in sets[0].samples.items()} == {
        'upper_arm': 100 * MS,
        'forearm': 101 * MS,
        'hand': 103 * MS,
    }


def test_samples_further_apart_than_the_tolerance_are_never_combined():
    sync = SampleSynchronizer(SEGMENTS, 5 * MS)
    # hand lags by 6 ms at a 20 ms period: never within 5 ms of the others.
    events = []
    for k in range(20):
        t = 100 * MS + k * 20 * MS
        events += [('upper_arm', t), ('forearm', t), ('hand', t + 6 * MS)]
    assert feed(sync, events) == []
    # Spread check: each pair within tolerance of the newest arrival, but 8 ms end to end.
    sync = SampleSynchronizer(SEGMENTS, 5 * MS)
    assert feed(sync, [('upper_arm', 0), ('hand', 8 * MS), ('forearm', 4 * MS)]) == []


def test_each_sample_is_used_once_and_dropped_samples_are_counted():
    sync = SampleSynchronizer(SEGMENTS, 2 * MS)
    events = [
        ('upper_arm', 0),
        ('upper_arm', 10 * MS),
        ('upper_arm', 20 * MS),
        ('forearm', 20 * MS),
        ('hand', 21 * MS),
        ('hand', 22 * MS),
    ]
    sets = feed(sync, events)
    assert len(sets) == 1  # the second hand sample has no unused partner left
    assert sync.counters.sets == 1
    assert sync.counters.skipped == {'upper_arm': 2, 'forearm': 0, 'hand': 0}
    feed(sync, [('hand', 21 * MS)])
    assert sync.counters.out_of_order['hand'] == 1


def test_interleaved_streams_at_400_hz_pair_up():
    sync = SampleSynchronizer(SEGMENTS, 5 * MS)
    rng = np.random.default_rng(1)
    events = []
    for k in range(400):
        t = k * 2_500_000
        for s in rng.permutation(SEGMENTS):
            events.append((str(s), t + int(rng.integers(0, 300_000))))
    sets = feed(sync, events)
    assert len(sets) >= 398
    assert all(s.spread_ns <= 5 * MS for s in sets)
    stamps = [s.stamp_ns for s in sets]
    assert stamps == sorted(stamps)


def test_buffer_overflow_counts_as_skipped():
    sync = SampleSynchronizer(SEGMENTS, MS, buffer_size=4)
    feed(sync, [('upper_arm', k * 10 * MS) for k in range(10)])
    assert sync.counters.skipped['upper_arm'] == 6
    with pytest.raises(KeyError, match='elbow'):
        sync.add('elbow', Sample(0, Q))


def test_npose_recorder_fills_its_window_and_calibrates():
    sync = SampleSynchronizer(SEGMENTS, MS)
    rec = NposeRecorder(window_ns=100 * MS)
    done = False
    for k in range(50):
        for s in SEGMENTS:
            out = sync.add(s, Sample(k * 5 * MS, (0.0, 0.0, np.sin(0.2), np.cos(0.2))))
            if out is not None and not done:
                done = rec.add(out)
    assert done and rec.count == 21  # 0 .. 100 ms
    cal = rec.calibrate()
    assert cal.segments['hand'].heading_rad == pytest.approx(0.4)


def test_npose_recorder_refuses_too_few_sets_and_motion():
    rec = NposeRecorder(window_ns=0, min_sets=10)
    sync = SampleSynchronizer(SEGMENTS, MS)
    for s in SEGMENTS:
        out = sync.add(s, Sample(0, Q))
    rec.add(out)
    with pytest.raises(CalibrationError, match='holds 1 time-aligned sample sets'):
        rec.calibrate()
    rec = NposeRecorder(window_ns=0, min_sets=1)
    for k in range(5):
        for s in SEGMENTS:
            out = sync.add(s, Sample((k + 1) * MS, Q, (0.0, 0.0, 1.0 if s == 'hand' else 0.0)))
        rec.add(out)
    with pytest.raises(CalibrationError, match="'hand' moved"):
        rec.calibrate()


@settings(deadline=None, max_examples=60)
@given(
    st.lists(
        st.tuples(st.sampled_from(SEGMENTS), st.integers(0, 200 * MS)), min_size=1, max_size=120
    ),
    st.integers(0, 10 * MS),
)
def test_sync_invariants_on_random_streams(events, tolerance_ns):
    sync = SampleSynchronizer(SEGMENTS, tolerance_ns, buffer_size=8)
    sets = feed(sync, events)
    used = [(name, s.stamp_ns) for out in sets for name, s in out.samples.items()]
    assert len(used) == len(set(used))  # every sample used at most once
    for out in sets:
        assert set(out.samples) == set(SEGMENTS)
        assert out.spread_ns <= tolerance_ns
        assert out.stamp_ns == max(s.stamp_ns for s in out.samples.values())
    c = sync.counters
    accepted = len(events) - sum(c.out_of_order.values())
    buffered = sum(len(b) for b in sync._buffers.values())
    # Every accepted sample is either used, skipped or still waiting in a buffer.
    assert accepted == len(used) + c.skipped_total + buffered


def test_a_repeated_stamp_after_its_set_was_emitted_is_out_of_order():
    # Found by hypothesis: the buffers are empty after a set, so the repeat must be caught by
    # the stamp remembered per segment, not by the buffer.
    sync = SampleSynchronizer(SEGMENTS, 0)
    events = [(s, 0) for s in SEGMENTS] * 2
    sets = feed(sync, events)
    assert len(sets) == 1
    assert sync.counters.out_of_order == dict.fromkeys(SEGMENTS, 1)
