"""Resampling of sampled streams onto other times, never across gaps.

Positions interpolate linearly, orientations by spherical linear interpolation (slerp).
A query time is valid only when it lies between two samples less than ``gap_limit_s`` apart;
everything else is NaN (positions) or reported invalid, so a dropout never becomes a straight
line that is then scored as if it had been measured.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def bracket(
    sample_t_s: FloatArray, query_t_s: FloatArray, gap_limit_s: float
) -> tuple[NDArray[np.intp], FloatArray, BoolArray]:
    """For each query time: left sample index, fraction towards the right sample, validity.

    ``sample_t_s`` must be strictly increasing. A query equal to the last sample is valid.
    """
    n = sample_t_s.shape[0]
    if n < 2:
        zeros = np.zeros(query_t_s.shape, dtype=np.intp)
        valid = np.zeros(query_t_s.shape, dtype=bool)
        if n == 1:
            valid = query_t_s == sample_t_s[0]
        return zeros, np.zeros(query_t_s.shape), valid
    left = np.searchsorted(sample_t_s, query_t_s, side='right') - 1
    left = np.clip(left, 0, n - 2)
    t0, t1 = sample_t_s[left], sample_t_s[left + 1]
    span = t1 - t0
    fraction = (query_t_s - t0) / span
    valid = (fraction >= 0.0) & (fraction <= 1.0) & (span <= gap_limit_s)
    return left, np.clip(fraction, 0.0, 1.0), valid


def interpolate_positions(
    sample_t_s: FloatArray, positions: FloatArray, query_t_s: FloatArray, gap_limit_s: float
) -> FloatArray:
    """Linear interpolation of (N, D) values at the query times; NaN rows where invalid.

    Valid exactly where :func:`bracket` says so; the values come from ``np.interp`` column by
    column (a C loop that walks sorted queries along the samples, several times cheaper than
    gathering both neighbours), exact at the sample times.
    """
    n = sample_t_s.shape[0]
    if n < 2:
        _, _, valid = bracket(sample_t_s, query_t_s, gap_limit_s)
        out = np.full((query_t_s.shape[0], positions.shape[1]), np.nan)
        out[valid] = positions[0]
        return out
    if query_t_s.shape[0] and 4 * query_t_s.shape[0] < n:
        # few queries (a window of a long track): only the samples around them, so the
        # cost follows the window, not the track; the intervals holding the first and the
        # last query stay whole, so validity is unchanged
        lo = max(int(np.searchsorted(sample_t_s, query_t_s.min(), side='right')) - 1, 0)
        hi = int(np.searchsorted(sample_t_s, query_t_s.max(), side='right')) + 1
        sample_t_s, positions = sample_t_s[lo:hi], positions[lo:hi]
        if sample_t_s.shape[0] < 2:  # every query outside the track
            return np.full((query_t_s.shape[0], positions.shape[1]), np.nan)
    out = np.empty((query_t_s.shape[0], positions.shape[1]))
    for c in range(positions.shape[1]):
        out[:, c] = np.interp(query_t_s, sample_t_s, positions[:, c])
    invalid = ~_valid(sample_t_s, query_t_s, gap_limit_s)
    if invalid.any():  # usually none: no masked assignment over every row
        out[invalid] = np.nan
    return out


def _valid(sample_t_s: FloatArray, query_t_s: FloatArray, gap_limit_s: float) -> BoolArray:
    """:func:`bracket`'s validity without its per-query neighbour search: inside the samples
    and not in an interval [t_i, t_i+1) longer than the gap limit (nor on the last sample
    when the last interval is one)."""
    n = sample_t_s.shape[0]
    valid: BoolArray = (query_t_s >= sample_t_s[0]) & (query_t_s <= sample_t_s[-1])
    gaps = np.flatnonzero(np.diff(sample_t_s) > gap_limit_s)
    if gaps.shape[0]:
        k = np.searchsorted(sample_t_s[gaps], query_t_s, side='right') - 1
        ends = sample_t_s[gaps[np.maximum(k, 0)] + 1]
        in_gap = (k >= 0) & (query_t_s < ends)
        if gaps[-1] == n - 2:
            in_gap |= query_t_s == sample_t_s[-1]
        valid &= ~in_gap
    return valid


def interpolate_orientations(
    sample_t_s: FloatArray, quaternions_xyzw: FloatArray, query_t_s: FloatArray, gap_limit_s: float
) -> tuple[FloatArray, BoolArray]:
    """Slerp of (N, 4) x, y, z, w quaternions at the query times and the validity mask.

    Invalid rows are NaN. Each pair of neighbours is interpolated the short way (the sign of
    the right one flipped when their dot product is negative); nearly equal neighbours fall back
    to normalised linear interpolation, which is what slerp tends to there.
    """
    left, fraction, valid = bracket(sample_t_s, query_t_s, gap_limit_s)
    out = np.full((query_t_s.shape[0], 4), np.nan)
    if not np.any(valid):
        return out, valid
    if sample_t_s.shape[0] < 2:
        out[valid] = quaternions_xyzw[0]
        return out, valid
    out[valid] = slerp(
        quaternions_xyzw[left[valid]], quaternions_xyzw[left[valid] + 1], fraction[valid]
    )
    return out, valid


def slerp(q0: FloatArray, q1: FloatArray, fraction: FloatArray) -> FloatArray:
    """Row-wise spherical linear interpolation between unit quaternions (N, 4) at (N,)."""
    q0 = q0 / np.linalg.norm(q0, axis=1, keepdims=True)
    q1 = q1 / np.linalg.norm(q1, axis=1, keepdims=True)
    dot = np.sum(q0 * q1, axis=1)
    q1 = np.where((dot < 0)[:, None], -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6
    safe = np.where(near, 1.0, sin_theta)
    w0 = np.where(near, 1.0 - fraction, np.sin((1.0 - fraction) * theta) / safe)
    w1 = np.where(near, fraction, np.sin(fraction * theta) / safe)
    q = w0[:, None] * q0 + w1[:, None] * q1
    return np.asarray(q / np.linalg.norm(q, axis=1, keepdims=True), dtype=np.float64)


def clean_series(
    t_s: FloatArray, values: FloatArray, name: str
) -> tuple[FloatArray, FloatArray, int]:
    """Sorted by time, duplicates and non-finite rows removed; returns (t, values, dropped)."""
    if t_s.shape[0] != values.shape[0]:
        raise ValueError(f'{name}: {t_s.shape[0]} stamps but {values.shape[0]} samples')
    if np.isfinite(t_s).all() and np.isfinite(values).all() and np.all(np.diff(t_s) > 0):
        return t_s, values, 0  # already clean: no copies (long sessions)
    finite = np.isfinite(t_s) & np.all(np.isfinite(values), axis=1)
    t, v = t_s[finite], values[finite]
    order = np.argsort(t, kind='stable')
    t, v = t[order], v[order]
    keep = np.ones(t.shape[0], dtype=bool)
    keep[1:] = np.diff(t) > 0
    t, v = t[keep], v[keep]
    return t, v, int(t_s.shape[0] - t.shape[0])


def find_gaps(t_s: FloatArray, gap_limit_s: float) -> list[tuple[float, float]]:
    """(start, end) of every interval between consecutive samples longer than the gap limit."""
    if t_s.shape[0] < 2:
        return []
    idx = np.flatnonzero(np.diff(t_s) > gap_limit_s)
    return [(float(t_s[i]), float(t_s[i + 1])) for i in idx]
