"""Clock synchronisation: server ticks -> host time from echoes and transmit stamps."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arm_tracking.natnet.clock import ClockSync

FREQ = 3_312_787  # the fixture server's clock
OFFSET_NS = 5_000_000_000_000  # host_ns - server_ns, what the estimators must recover


def server_ticks(host_ns: int) -> int:
    return (host_ns - OFFSET_NS) * FREQ // 1_000_000_000


def test_echo_with_symmetric_delay_recovers_the_offset():
    clock = ClockSync(FREQ)
    sent = 6_000_000_000_000
    one_way = 300_000  # 0.3 ms each way
    clock.add_echo(sent, server_ticks(sent + one_way), sent + 2 * one_way)
    assert clock.source == 'echo'
    # within one tick (0.3 us) of the true offset
    assert clock.offset_ns() == pytest.approx(OFFSET_NS, abs=1e9 / FREQ + 1)


def test_echo_keeps_the_smallest_round_trip():
    clock = ClockSync(FREQ)
    t = 6_000_000_000_000
    # a slow, asymmetric round trip (request delayed 20 ms) and then a fast one
    clock.add_echo(t, server_ticks(t + 20_000_000), t + 20_100_000)
    clock.add_echo(t + 10**9, server_ticks(t + 10**9 + 50_000), t + 10**9 + 100_000)
    assert clock.echo_rtt_ns == 100_000
    assert clock.offset_ns() == pytest.approx(OFFSET_NS, abs=1_000)


def test_transmit_minimum_filter_approaches_the_offset_from_above():
    clock = ClockSync(FREQ)
    t = 7_000_000_000_000
    transits = [900_000, 400_000, 2_500_000, 150_000, 700_000]
    for k, transit in enumerate(transits):
        sent = t + k * 4_166_667
        clock.add_transmit(server_ticks(sent), sent + transit)
    assert clock.source == 'transmit-min'
    estimate = clock.offset_ns()
    assert estimate is not None
    assert estimate + 1_000 >= OFFSET_NS  # never below the truth (transit >= 0), tick rounding
    assert estimate - OFFSET_NS == pytest.approx(150_000, abs=1_000)


def test_a_server_clock_jump_resets_the_estimate():
    clock = ClockSync(FREQ)
    t = 7_000_000_000_000
    clock.add_transmit(server_ticks(t), t + 100_000)
    # Motive restarted: its clock now reads 60 s later than before for the same instant
    later = t + 1_000_000_000
    jumped_ticks = server_ticks(later) + 60 * FREQ
    clock.add_transmit(jumped_ticks, later + 100_000)
    assert clock.resets == 1
    estimate = clock.offset_ns()
    assert estimate == pytest.approx(OFFSET_NS - 60 * 10**9 + 100_000, abs=1_000)


def test_samples_leave_the_window():
    clock = ClockSync(FREQ, window_s=1.0)
    t = 7_000_000_000_000
    clock.add_transmit(server_ticks(t), t + 100_000)  # the best sample...
    clock.add_transmit(server_ticks(t + 2 * 10**9), t + 2 * 10**9 + 500_000)
    estimate = clock.offset_ns()
    assert estimate is not None
    assert estimate - OFFSET_NS == pytest.approx(500_000, abs=1_000)  # ...has expired


def test_latencies():
    clock = ClockSync(FREQ)
    host = 8_000_000_000_000
    mid = server_ticks(host)
    received = server_ticks(host + 3_000_000)
    transmit = server_ticks(host + 4_000_000)
    clock.add_transmit(transmit, host + 5_000_000)  # 1 ms transit: offset estimate +1 ms
    lat = clock.latency(mid, received, transmit, host + 5_000_000)
    assert lat.system_s == pytest.approx(0.004, abs=1e-6)
    assert lat.software_s == pytest.approx(0.001, abs=1e-6)
    # with only transmit stamps the transit is absorbed into the offset
    assert lat.transit_s == pytest.approx(0.0, abs=1e-6)
    assert lat.client_s == pytest.approx(0.004, abs=1e-6)
    assert clock.to_host_ns(mid) == pytest.approx(host + 1_000_000, abs=1_000)


def test_nothing_before_the_first_sample():
    clock = ClockSync(FREQ)
    assert clock.offset_ns() is None
    assert clock.to_host_ns(123) is None
    lat = clock.latency(1, 2, 3, 4)
    assert lat.transit_s is None and lat.client_s is None


def test_zero_frequency_is_refused():
    with pytest.raises(ValueError, match='clock frequency must be positive'):
        ClockSync(0)


@settings(max_examples=50, deadline=None)
@given(
    # arrivals in order (transit below the frame period), as a socket delivers them
    transits_us=st.lists(st.integers(0, 2700), min_size=1, max_size=300),
    rtts_us=st.lists(st.integers(0, 5000), max_size=20),
)
def test_window_minima_equal_brute_force(transits_us, rtts_us):
    clock = ClockSync(FREQ, window_s=0.2)
    t = 9_000_000_000_000
    period = 2_777_778  # 360 Hz
    seen = []
    echoes = []
    for k, transit in enumerate(transits_us):
        now = t + k * period
        clock.add_transmit(server_ticks(now), now + transit * 1000)
        seen.append((now + transit * 1000, transit))
        if k < len(rtts_us):
            rtt = rtts_us[k] * 1000
            clock.add_echo(now - rtt, server_ticks(now - rtt // 2), now)
            echoes.append((now, rtt))
    last = seen[-1][0]
    window = [tr for when, tr in seen if when >= last - 200_000_000]
    recent_echoes = [rtt for when, rtt in echoes if when >= last - 200_000_000]
    if recent_echoes:
        assert clock.echo_rtt_ns == min(recent_echoes)
        assert clock.offset_ns() == pytest.approx(OFFSET_NS, abs=2_000)
    else:
        assert clock.offset_ns() == pytest.approx(OFFSET_NS + 1000 * min(window), abs=1_000)
