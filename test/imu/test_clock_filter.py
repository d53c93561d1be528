"""Device clock -> host time: jitter and bursts removed, drift followed, wraps and steps."""

from __future__ import annotations

import numpy as np

from arm_tracking.imu.clock_filter import ClockFilter, TickUnwrapper
from arm_tracking.imu.xbus_ids import SAMPLE_TIME_FINE_WRAP

RATE_HZ = 400.0
WARM_UP_S = 5.0  # the filter needs a few seconds of samples before its line is sharp


MIN_DELAY_S = 0.001  # the fastest a sample ever gets from the device to the host


def simulated_arrivals(seconds: float, drift_ppm: float, seed: int, jitter_s: float = 0.002):
    """True sample times, device clock readings and host arrival times of a USB stream:
    exponential jitter (mean and std ``jitter_s``) on top of ``MIN_DELAY_S``, plus bursts where
    a 30 ms stall releases samples at once."""
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE_HZ)
    true_s = 1_000.0 + np.arange(n) / RATE_HZ
    device_s = 3.0 + (true_s - true_s[0]) * (1.0 + drift_ppm * 1e-6)
    arrival_s = true_s + MIN_DELAY_S + rng.exponential(jitter_s, n)
    for stall in rng.uniform(true_s[0], true_s[-1], int(seconds)):
        held = (true_s >= stall) & (true_s < stall + 0.03)
        arrival_s[held] = np.maximum(arrival_s[held], stall + 0.03)
    arrival_s = np.maximum.accumulate(arrival_s)  # a serial stream arrives in order
    return true_s, device_s, arrival_s


def run_filter(device_s, arrival_s, f=None):
    f = f or ClockFilter()
    pairs = zip(device_s, arrival_s, strict=True)
    stamps = np.array([f.update(d, round(a * 1e9)) for d, a in pairs])
    return f, stamps * 1e-9


def test_jitter_and_bursts_removed_and_50ppm_drift_followed():
    true_s, device_s, arrival_s = simulated_arrivals(40.0, drift_ppm=50.0, seed=3)
    assert np.std(arrival_s - true_s) > 2e-3  # the input really is that noisy
    f, stamps = run_filter(device_s, arrival_s)
    settled = true_s >= true_s[0] + WARM_UP_S
    error = stamps[settled] - true_s[settled]
    assert np.std(error) <= 0.1e-3
    assert abs(f.skew + 50e-6) < 5e-6  # host runs 50 ppm slower than the device clock
    assert f.resets == 0
    assert np.all(np.diff(stamps[settled]) > 0)


def test_stamps_carry_the_minimum_delay_whatever_the_load():
    # A loaded host delays samples more on average (jitter 10 ms, in order, so the mean line
    # sits ~19 ms late) than an idle one (2 ms), but not at best: stamps stay near true time +
    # the minimum delay in both cases.
    for jitter_s, bias_limit_s in ((0.002, 0.2e-3), (0.010, 1.0e-3)):
        true_s, device_s, arrival_s = simulated_arrivals(30.0, 20.0, seed=7, jitter_s=jitter_s)
        f, stamps = run_filter(device_s, arrival_s)
        settled = true_s >= true_s[0] + WARM_UP_S
        bias = np.mean(stamps[settled] - true_s[settled]) - MIN_DELAY_S
        assert abs(bias) < bias_limit_s, (jitter_s, bias)
        assert f.excess_delay_s > jitter_s  # what the envelope removed


def test_without_drift_estimate_the_drift_would_show():
    true_s, device_s, arrival_s = simulated_arrivals(40.0, drift_ppm=50.0, seed=5)
    naive = arrival_s[0] + (device_s - device_s[0])  # no skew term: error grows 50 us/s
    settled = true_s >= true_s[0] + WARM_UP_S
    assert np.std(naive[settled] - true_s[settled]) > 0.3e-3


def test_clock_step_restarts_the_fit():
    true_s, device_s, arrival_s = simulated_arrivals(6.0, drift_ppm=0.0, seed=1)
    device_s[len(device_s) // 2 :] -= 2.0  # device restarted its clock
    f, stamps = run_filter(device_s, arrival_s)
    assert f.resets == 1
    tail = slice(len(device_s) // 2 + 400, None)
    assert np.std(stamps[tail] - true_s[tail]) < 1e-3


def test_unwrapper_undoes_the_daily_wrap_of_sample_time_fine():
    u = TickUnwrapper()
    near_midnight = SAMPLE_TIME_FINE_WRAP - 50
    seconds = [u.seconds((near_midnight + 25 * k) % SAMPLE_TIME_FINE_WRAP) for k in range(5)]
    assert np.allclose(np.diff(seconds), 25 / 10_000)
    assert seconds[-1] > seconds[0]
