"""ImuSerialLink without ROS: a real pty, stamps on the caller's clock, survival of failures."""

from __future__ import annotations

import itertools
import time

import pytest

from arm_tracking.imu.serial_link import ImuSerialLink, LinkSettings
from arm_tracking.simulation.line_imu_device import SimulatedLineImu


def wait_until(predicate, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, 'timed out'
        time.sleep(0.02)


def test_link_stamps_on_the_given_clock_and_survives_a_failing_consumer():
    device = SimulatedLineImu(rate_hz=60.0)
    device.start()
    received: list[int] = []
    failures = [1]

    def on_sample(_sample, stamp_ns: int) -> None:
        if failures[0]:
            failures[0] -= 1
            raise ValueError('consumer bug')
        received.append(stamp_ns)

    offset_ns = 10**15  # a clock far from time.time(): stamps must follow it
    settings = LinkSettings(port=device.port, protocol='line', reconnect_min_s=0.05)
    link = ImuSerialLink(settings, on_sample, lambda: time.time_ns() + offset_ns)
    link.start()
    try:
        wait_until(lambda: len(received) >= 40, 10.0)
    finally:
        link.stop()
        device.stop()
    assert link.connects == 2  # the failure closed the port; the link reconnected
    assert received == sorted(received)
    assert abs(received[-1] - (time.time_ns() + offset_ns)) < 5 * 10**9
    steps = [b - a for a, b in itertools.pairwise(received[5:])]
    assert sorted(steps)[len(steps) // 2] / 1e9 == pytest.approx(1 / 60, rel=0.05)
