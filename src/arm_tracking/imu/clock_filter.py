"""Mapping a device's sample clock onto host time: unwrap, then a robust drifting-line fit.

Arrival times on the host carry USB / Bluetooth jitter (milliseconds, one-sided, in bursts when
the OS delivers several packets at once) while the device clock is steady but runs at its own
rate. The filter models ``host = offset + (1 + skew) * device`` and fits offset and skew by
exponentially weighted least squares over the recent past (``time_constant_s``), so white
jitter averages out (error ~ jitter / sqrt(samples in the window)) and slow drift is followed
without lag (a line is fitted exactly). Late outliers (bursts, stalls) are excluded by a
residual test against a running scale; a sustained run of outliers means the clocks stepped
(device reset, reconnect) and the filter restarts.

Stamps follow the lower envelope, not the mean: transport delay is one-sided (a sample never
arrives before it was sent) and its mean grows with host load, while its minimum does not. So
the stamp is the fitted line (its skew) moved down through the earliest-arriving sample of the
last ``envelope_window_s``, i.e. arrival minus the *minimum* transport delay; the NatNet clock
(:mod:`arm_tracking.natnet.clock`) uses the same minimum filter. That minimum delay itself
cannot be observed from arrivals alone and is left as a documented bias (add it with
``latency_s``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from arm_tracking.imu.xbus_ids import SAMPLE_TIME_FINE_HZ, SAMPLE_TIME_FINE_WRAP


@dataclass
class TickUnwrapper:
    """Counter ticks (wrapping at ``wrap``) -> continuous seconds since the first tick seen."""

    tick_hz: float = SAMPLE_TIME_FINE_HZ
    wrap: int = SAMPLE_TIME_FINE_WRAP
    _last: float | None = None
    _offset: float = 0

    def reset(self) -> None:
        self._last = None
        self._offset = 0

    def seconds(self, ticks: float) -> float:
        last = self._last
        if last is not None:
            step = ticks - last
            if step < -self.wrap // 2:
                self._offset += self.wrap  # wrapped forwards (midnight)
            elif step > self.wrap // 2:
                self._offset -= self.wrap  # a late packet from before the wrap
        self._last = ticks
        return (ticks + self._offset) / self.tick_hz


@dataclass
class ClockFilter:
    """Device time (s, continuous) + arrival time (ns, host clock) -> measurement stamp (ns)."""

    time_constant_s: float = 20.0
    outlier_sigma: float = 3.0
    outlier_floor_s: float = 1.0e-3
    reset_after_s: float = 1.0  # of device time spent rejecting every sample
    max_skew: float = 1.0e-3  # 1000 ppm: beyond any crystal; clamps early-fit noise
    skew_prior_s2: float = 0.05  # ridge on the skew while the window is short
    latency_s: float = 0.0  # known constant transport delay subtracted from stamps
    max_gap_s: float = 5.0  # device time jumps larger than this restart the fit
    envelope_window_s: float = 10.0  # of device time searched for the earliest arrival

    def __post_init__(self) -> None:
        self.resets = 0
        self.rejected = 0
        self.reset()
        self.resets = 0

    def reset(self) -> None:
        self._x0: float | None = None
        self._y0_ns = 0
        self._n = 0
        self._mx = self._my = 0.0
        self._cxx = self._cxy = 0.0
        self._var_r = 0.0
        self._last_x = 0.0
        self._reject_since: float | None = None
        # Sliding-window minimum of (arrival - line) as a monotonic deque of (x, y, key), key
        # = y - slope * x when inserted. Offset updates shift every residual alike, so the
        # front stays the minimum; only slope updates (tiny once settled) could reorder.
        self._envelope: deque[tuple[float, float, float]] = deque()
        self.resets += 1

    @property
    def skew(self) -> float:
        """Estimated host-vs-device rate difference (-50e-6: device clock 50 ppm fast)."""
        return self._slope()

    def _slope(self) -> float:
        b = self._cxy / (self._cxx + self.skew_prior_s2 / max(self._n, 1))
        return max(-self.max_skew, min(self.max_skew, b))

    def _predict(self, x: float) -> float:
        return self._my + self._slope() * (x - self._mx)

    def update(self, device_time_s: float, arrival_ns: int) -> int:
        """Feed one sample; returns its host-clock stamp in ns."""
        if self._x0 is None:
            self._x0 = device_time_s
            self._y0_ns = arrival_ns
        x = device_time_s - self._x0
        if self._n and (x < self._last_x - 1e-6 or x - self._last_x > self.max_gap_s):
            self.reset()  # device clock restarted or jumped
            return self.update(device_time_s, arrival_ns)
        y = (arrival_ns - self._y0_ns) * 1e-9 - x
        if self._n >= 8:
            r = y - self._predict(x)
            limit = self.outlier_sigma * math.sqrt(self._var_r) + self.outlier_floor_s
            if abs(r) > limit:
                self.rejected += 1
                if self._reject_since is None:
                    self._reject_since = x
                elif x - self._reject_since > self.reset_after_s:
                    self.reset()
                    return self.update(device_time_s, arrival_ns)
                self._last_x = x
                return self._stamp(x)
            self._reject_since = None
        self._n += 1
        alpha = max(1.0 / self._n, min(1.0, (x - self._last_x) / self.time_constant_s))
        if self._n >= 2:
            r = y - self._predict(x)
            self._var_r += alpha * (r * r - self._var_r)
        dx = x - self._mx
        dy = y - self._my
        self._mx += alpha * dx
        self._my += alpha * dy
        self._cxx = (1.0 - alpha) * (self._cxx + alpha * dx * dx)
        self._cxy = (1.0 - alpha) * (self._cxy + alpha * dx * dy)
        self._last_x = x
        self._add_to_envelope(x, y)
        return self._stamp(x)

    def _add_to_envelope(self, x: float, y: float) -> None:
        envelope = self._envelope
        key = y - self._slope() * x
        while envelope and envelope[-1][2] >= key:
            envelope.pop()
        envelope.append((x, y, key))
        while envelope[0][0] < x - self.envelope_window_s:
            envelope.popleft()

    @property
    def excess_delay_s(self) -> float:
        """Mean minus minimum transport delay over the window (s): what the envelope removes."""
        if not self._envelope:
            return 0.0
        x, y, _ = self._envelope[0]
        return self._predict(x) - y

    def _stamp(self, x: float) -> int:
        if self._envelope:  # the fitted slope through the earliest arrival
            x_min, y_min, _ = self._envelope[0]
            line = y_min + self._slope() * (x - x_min)
        else:
            line = self._predict(x)
        return self._y0_ns + round((x + line - self.latency_s) * 1e9)
