"""Signals and searches of the temporal alignment: joint speed, its period average, the FFT
cross-correlation, a one-dimensional minimiser and a robust line fit."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from arm_tracking.geometry.vectors import row_norms
from arm_tracking.timeseries import Track, interpolate_positions

FloatArray = NDArray[np.float64]


def speed(
    track: Track, query_t_s: FloatArray, half_window_s: float, gap_limit_s: float
) -> FloatArray:
    """|p(t + h) - p(t - h)| / 2h at the query times (NaN where either end is in a gap)."""
    ahead = interpolate_positions(
        track.t_s, track.position_m, query_t_s + half_window_s, gap_limit_s
    )
    behind = interpolate_positions(
        track.t_s, track.position_m, query_t_s - half_window_s, gap_limit_s
    )
    return np.asarray(row_norms(ahead - behind) / (2.0 * half_window_s))


def grid_speed(
    track: Track, grid_t_s: FloatArray, step_s: float, half_window_s: float, gap_limit_s: float
) -> FloatArray:
    """``speed`` at the times of a regular grid (``grid``'s: t0 + k step_s). When the half
    window is a whole number of steps (xcorr's grid is half of it), both ends of every
    difference are grid points too: each position is interpolated once, not twice."""
    shift = round(half_window_s / step_s)
    n = grid_t_s.shape[0]
    if n == 0 or shift < 1 or abs(shift * step_s - half_window_s) > 1e-9 * half_window_s:
        return speed(track, grid_t_s, half_window_s, gap_limit_s)
    times = grid_t_s[0] + step_s * np.arange(-shift, n + shift, dtype=np.float64)
    p = interpolate_positions(track.t_s, track.position_m, times, gap_limit_s)
    return np.asarray(row_norms(p[2 * shift :] - p[: -2 * shift]) / (2.0 * half_window_s))


def grid(start_s: float, end_s: float, step_s: float) -> FloatArray:
    n = int(np.floor((end_s - start_s) / step_s)) + 1
    return start_s + step_s * np.arange(max(n, 0), dtype=np.float64)


def zscore(signal: FloatArray) -> FloatArray | None:
    valid = np.isfinite(signal)
    if np.count_nonzero(valid) < 10:
        return None
    values = signal[valid]
    std = float(np.std(values))
    if not std > 0:
        return None
    out = np.zeros_like(signal)
    out[valid] = (values - np.mean(values)) / std
    return out


def cross_correlation(a: FloatArray, b: FloatArray) -> FloatArray:
    """Full cross-correlation c[k] = sum_n a[n + k] b[n] for k = -(len(b) - 1) .. len(a) - 1,
    by FFT (numpy only; the same as ``scipy.signal.correlate(a, b, 'full')``)."""
    n = a.shape[0] + b.shape[0] - 1
    size = 1 << (n - 1).bit_length()
    spectrum = np.fft.rfft(a, size) * np.conj(np.fft.rfft(b, size))
    full = np.fft.irfft(spectrum, size)
    # lags -(len(b) - 1) .. -1 wrap to the end of the circular result
    return np.concatenate([full[size - (b.shape[0] - 1) :], full[: a.shape[0]]])


def circular_cross_correlation(a: FloatArray, b: FloatArray) -> FloatArray:
    """Circular cross-correlation c[k] = sum_n a[(n + k) mod N] b[n], k = 0 .. N - 1, of two
    signals of one length N: the full linear one (power-of-two FFTs) folded at N. An FFT of
    length N itself costs ~20x more when N has a large prime factor, and a grid's N is any."""
    n = a.shape[0]
    if b.shape[0] != n:
        raise ValueError(f'circular cross-correlation of lengths {n} and {b.shape[0]}')
    if n == 0:
        return np.zeros(0)
    full = cross_correlation(a, b)  # lag L at index L + n - 1
    out = full[n - 1 :].copy()  # lags 0 .. n - 1
    out[1:] += full[: n - 1]  # lags k - n, wrapped onto k
    return out


def overlap_counts(a_defined: FloatArray, b_defined: FloatArray) -> FloatArray:
    """``cross_correlation`` of two 0/1 masks (how many samples overlap at each lag), in
    closed form when both are all ones (the usual case: no gap), else by FFT."""
    if not (np.all(a_defined == 1.0) and np.all(b_defined == 1.0)):
        return cross_correlation(a_defined, b_defined)
    n_a, n_b = a_defined.shape[0], b_defined.shape[0]
    k = np.arange(-(n_b - 1), n_a)
    counts = np.maximum(np.minimum(n_b, n_a - k) - np.maximum(0, -k), 0)
    return np.asarray(counts, dtype=np.float64)


def parabolic_minimum(
    f: Callable[[float], float],
    lo: float,
    hi: float,
    tolerance: float,
    max_evaluations: int = 60,
) -> float:
    """Minimum of a unimodal function on [lo, hi], to within ``tolerance``.

    Successive parabolic interpolation: the next point is the vertex of the parabola through
    the best point and its two neighbours. Where that parabola is not convex or its vertex
    falls outside the bracket, a golden-section step is taken instead; once the vertex is
    within ``tolerance`` of the best point, the points at +-tolerance close the bracket. Near a
    smooth minimum this needs about six evaluations where golden section needs ~15 (1e-5 of a
    10 ms bracket); a kink or a flat stretch only costs golden steps.
    """
    points = {x: f(x) for x in (lo, 0.5 * (lo + hi), hi)}
    while len(points) < max_evaluations:
        xs = sorted(points)
        i = min(range(len(xs)), key=lambda k: points[xs[k]])
        a, b, c = xs[max(i - 1, 0)], xs[i], xs[min(i + 1, len(xs) - 1)]
        if c - a <= 2.0 * tolerance * (1.0 + 1e-9):
            return b
        fa, fb, fc = points[a], points[b], points[c]
        denominator = (b - a) * (fb - fc) - (b - c) * (fb - fa)
        vertex = float('nan')
        if denominator < 0:  # convex through the three points
            numerator = (b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)
            vertex = b - 0.5 * numerator / denominator
        if abs(vertex - b) < tolerance:
            probes = [x for x in (b - tolerance, b + tolerance) if a < x < c and x not in points]
            if probes:
                points.update({x: f(x) for x in probes})
                continue
        if not a < vertex < c or vertex in points:  # golden step into the larger half
            vertex = b + 0.381966 * ((c - b) if c - b > b - a else (a - b))
        points[vertex] = f(vertex)
    return min(points, key=lambda x: points[x])


SPEED_SUBSAMPLES = 4  # points per IMU sample period in the period-averaged speed
# Averaged over two periods: with linear interpolation that is a cubic B-spline kernel on the
# samples, whose noise hardly depends on the phase (over one period, a quadratic one: +-5 %).
SPEED_AVERAGED_PERIODS = 2
SPEED_CHUNK = 1 << 18  # grid points per speed() call (bounded temporaries on long sessions)


def period_averaged_speed(
    track: Track, half_window_s: float, gap_limit_s: float
) -> Callable[[FloatArray], FloatArray]:
    """``speed`` of ``track`` averaged over SPEED_AVERAGED_PERIODS sample periods (a moving
    mean of SPEED_SUBSAMPLES points per period), as a function of time (linear interpolation; NaN
    outside the track and wherever the average touches a gap).

    An hour at 400 Hz is millions of grid points per joint: the speed is computed in chunks
    and the result kept as float32 on an implicit regular grid (no time array). The grid step
    divides the half window (a whole number of steps, about SPEED_SUBSAMPLES per period), so
    ``grid_speed`` interpolates each position once, not twice.
    """
    h = half_window_s
    shift = max(1, round(h * SPEED_SUBSAMPLES / track.median_period_s()))
    step = h / shift
    sub = SPEED_SUBSAMPLES * SPEED_AVERAGED_PERIODS
    t0 = track.start_s + h
    n = max(0, int(np.floor((track.end_s - h - t0) / step)) + 1)
    v = np.empty(n, dtype=np.float32)
    for a in range(0, n, SPEED_CHUNK):
        b = min(n, a + SPEED_CHUNK)
        chunk_t_s = t0 + step * np.arange(a, b, dtype=np.float64)
        v[a:b] = grid_speed(track, chunk_t_s, step, h, gap_limit_s)
    valid = np.isfinite(v)
    complete = bool(valid.all())  # no gap: no counts of valid points needed
    sums = np.zeros(n + 1)
    np.cumsum(v if complete else np.where(valid, v, 0.0), dtype=np.float64, out=sums[1:])
    mean = ((sums[sub:] - sums[:-sub]) / sub).astype(np.float32)
    if not complete:
        counts = np.concatenate([[0], np.cumsum(valid)])
        mean[(counts[sub:] - counts[:-sub]) < sub] = np.nan
        del counts
    del v, valid, sums
    first = t0 + 0.5 * (sub - 1) * step  # the time of mean[0]

    slope = np.diff(mean)  # per grid step: the interpolation is mean[k] + f slope[k]
    last = mean.shape[0] - 1

    def at(query_t_s: FloatArray) -> FloatArray:
        x = (np.asarray(query_t_s, dtype=np.float64) - first) / step
        if last < 1 or x.size == 0:
            return np.full(x.shape, np.nan)
        if x.min() >= 0 and x.max() <= last:  # all inside (a window's queries): no mask
            k = np.minimum(x.astype(np.int64), last - 1)
            x -= k  # the fraction
            x *= slope[k]
            x += mean[k]
            return x
        out = np.full(x.shape, np.nan)
        inside = (x >= 0) & (x <= last)
        xi = x[inside]
        k = np.minimum(np.floor(xi).astype(np.int64), last - 1)
        out[inside] = mean[k] + (xi - k) * slope[k]
        return out

    return at
