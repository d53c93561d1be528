"""Diagnostics levels of an IMU link from its state and what its counters did lately."""

from __future__ import annotations

from arm_tracking.imu.link_health import ERROR, OK, WARN, LinkHealth

QUIET = {'checksum_errors': 3, 'dropped_samples': 1, 'device_errors': {}, 'clipped_samples': {}}


def test_levels_follow_state_staleness_and_new_problems():
    h = LinkHealth(stale_after_s=1.0)
    assert h.assess('streaming', '', 0.01, 400.0, QUIET)[0] == WARN  # first report: new counts
    assert h.assess('streaming', '', 0.01, 400.0, QUIET) == (OK, 'streaming at 400 Hz')
    assert h.assess('streaming', '', 2.5, 0.0, QUIET) == (WARN, 'no samples for 2.5 s')
    overflow = {**QUIET, 'device_errors': {'0x29 data overflow': 1}}
    level, message = h.assess('streaming', '', 0.01, 400.0, overflow)
    assert level == WARN and '0x29' in message
    assert h.assess('streaming', '', 0.01, 400.0, overflow)[0] == OK  # nothing new
    clipped = {**overflow, 'clipped_samples': {'acc': 2, 'gyr': 0}}
    assert h.assess('streaming', '', 0.01, 400.0, clipped) == (
        WARN,
        'sensor clipping in 2 samples',
    )
    assert h.assess('disconnected', 'port: gone', 5.0, 0.0, clipped) == (ERROR, 'port: gone')
    assert h.assess('connecting', '', 5.0, 0.0, clipped) == (WARN, 'connecting')
    assert h.assess('connecting', 'port: no ack', 5.0, 0.0, clipped)[0] == ERROR
