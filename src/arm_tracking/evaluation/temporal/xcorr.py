"""``xcorr``: the clock offset (and skew) from the cross-correlation of joint speeds.

A joint's speed is invariant under the rotation and translation between the frames and only
scaled by k0, so it needs no spatial alignment. Speeds are centred differences over
+-``smoothing_s`` (the same filter on both sides, so no phase bias). Three steps:

1. coarse: the peak of the normalised correlation of the z-scored speeds on a common grid
   (:func:`coarse_peak`), within +-``max_offset_s``;
2. refined below one grid step (:class:`OffsetRefinement`): the offset minimising the squared
   difference between the OptiTrack speed and the affinely scaled IMU speed read at shifted
   times, a scan of a few grid steps, then the vertex of a least-squares parabola through the
   costs around the best;
3. windows: each of several windows finds its own offset (steps 1 and 2, searched near the
   whole session's peak: within what a plausible skew drifts), windows whose peak is unresolved
   or whose fit is poor left out; a line through them gives the offset's standard error and,
   when asked for and significant and plausible, the skew (:func:`windowed_offsets`,
   :mod:`.clock`).

Before any of it, the correlation peak must stand out from its noise
(``observability.peak_sharpness`` on the speeds of the overlap, :func:`speed_sharpness`), else
the offset is not observable and the evaluation stops (DegenerateSignalError).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from arm_tracking.evaluation.errors import DegenerateSignalError
from arm_tracking.evaluation.observability import (
    SHARPNESS_GUARD_S,
    PeakSharpness,
    check_temporal,
    peak_sharpness,
)
from arm_tracking.evaluation.temporal.base import SpatialFit, TimeAlignment
from arm_tracking.evaluation.temporal.clock import ClockFit, fit_clock
from arm_tracking.evaluation.temporal.signals import (
    cross_correlation,
    grid,
    grid_speed,
    overlap_counts,
    parabolic_minimum,
    period_averaged_speed,
    zscore,
)
from arm_tracking.timeseries import Track

if TYPE_CHECKING:
    from arm_tracking.evaluation.config import EvaluationConfig, TemporalConfig

FloatArray = NDArray[np.float64]
Window = tuple[float, float]

MIN_SPEED_STD_M_S = 1e-3  # a joint moving less has no speed signal to correlate
MIN_WINDOW_S = 2.5  # windows of the windowed offsets: at least this long ...
MIN_WINDOWS = 8  # ... and, where the session allows, at least this many ...
MAX_WINDOWS = 120  # ... and at most this many
WINDOW_MARGIN_S = 0.02  # a window's peak is searched within the plausible skew's drift plus this
MIN_CHECK_WINDOWS = 4  # windows that check the whole-session offset
WINDOW_MISFIT = 5.0  # windows whose cost exceeds this times the median window's are left out
PARABOLA_POINTS = 21  # costs the refined offset's parabola is fitted through
REFINE_MAX_POINTS = 15_000  # per joint, for the continuous offset refinement


class CrossCorrelation:
    name = 'xcorr'
    description = 'cross-correlation of joint speeds, refined below one sample; skew optional'

    def align(
        self,
        imu: Mapping[str, Track],
        optitrack: Mapping[str, Track],
        config: EvaluationConfig,
        fit: SpatialFit,
    ) -> TimeAlignment:
        return xcorr(imu, optitrack, config.temporal, config.gap_limit_s)


METHOD = CrossCorrelation()


@dataclass(frozen=True)
class JointSpeeds:
    """One joint's z-scored speed on a regular grid of each side's clock."""

    joint: str
    imu_t_s: FloatArray  # grid on the IMU-side clock
    imu_z: FloatArray  # z-scored speed there (0 where undefined)
    imu_defined: FloatArray  # 1 where the speed is defined, else 0
    optitrack_t_s: FloatArray
    optitrack_z: FloatArray
    optitrack_defined: FloatArray
    optitrack_m_s: FloatArray  # the speed itself (NaN where undefined): the refinement's target


def joint_speeds(
    joint: str, imu: Track, optitrack: Track, *, step_s: float, smoothing_s: float, gap_s: float
) -> JointSpeeds | None:
    """The joint's speeds on both grids, or None when either side barely moves."""
    h = smoothing_s
    t_i = grid(imu.start_s + h, imu.end_s - h, step_s)
    t_o = grid(optitrack.start_s + h, optitrack.end_s - h, step_s)
    s_i = grid_speed(imu, t_i, step_s, h, gap_s)
    if not np.nanstd(s_i) >= MIN_SPEED_STD_M_S:  # e.g. the shoulder, arm_base's origin
        return None
    s_o = grid_speed(optitrack, t_o, step_s, h, gap_s)
    if not np.nanstd(s_o) >= MIN_SPEED_STD_M_S:
        return None
    z_i, z_o = zscore(s_i), zscore(s_o)
    if z_i is None or z_o is None or t_i.shape[0] < 2 or t_o.shape[0] < 2:
        return None
    defined_i = np.isfinite(s_i).astype(float)
    defined_o = np.isfinite(s_o).astype(float)
    return JointSpeeds(joint, t_i, z_i, defined_i, t_o, z_o, defined_o, s_o)


def coarse_peak(
    speeds: Sequence[JointSpeeds],
    step_s: float,
    max_offset_s: float,
    window: Window | None,
    around: tuple[float, float] | None = None,
) -> tuple[float, float] | None:
    """(offset, normalised correlation) at the correlation peak over +-max_offset_s, using the
    OptiTrack samples in ``window`` (all when None); None when nothing overlaps. ``around``
    (centre, radius): only offsets that near the centre, and None when the peak there lies on
    the edge of that range (not resolved)."""
    m = int(np.ceil(max_offset_s / step_s))
    score, count = np.zeros(2 * m + 1), np.zeros(2 * m + 1)
    for s in speeds:
        o0, o1, i0, i1 = 0, s.optitrack_t_s.shape[0], 0, s.imu_t_s.shape[0]
        if window is not None:
            o0, o1 = np.searchsorted(s.optitrack_t_s, window)
            i0, i1 = np.searchsorted(
                s.imu_t_s, [window[0] - max_offset_s - step_s, window[1] + max_offset_s + step_s]
            )
        if o1 - o0 < 10 or i1 - i0 < 10:
            continue
        corr = cross_correlation(s.optitrack_z[o0:o1], s.imu_z[i0:i1])
        overlap = overlap_counts(s.optitrack_defined[o0:o1], s.imu_defined[i0:i1])
        lags = np.arange(-(i1 - i0 - 1), o1 - o0)
        shift = np.rint((s.optitrack_t_s[o0] - s.imu_t_s[i0] + lags * step_s) / step_s)
        index = shift.astype(np.int64)
        inside = np.abs(index) <= m
        np.add.at(score, index[inside] + m, corr[inside])
        np.add.at(count, index[inside] + m, np.rint(overlap[inside]))
    if not np.any(count > 0):
        return None
    with np.errstate(invalid='ignore', divide='ignore'):
        normalised = np.where(
            count >= max(0.25 * float(np.max(count)), 10), score / count, -np.inf
        )
    lo, hi = 0, 2 * m
    if around is not None:
        centre, radius = around
        lo = max(0, int(np.floor((centre - radius) / step_s)) + m)
        hi = min(2 * m, int(np.ceil((centre + radius) / step_s)) + m)
    best = lo + int(np.argmax(normalised[lo : hi + 1]))
    if not np.isfinite(normalised[best]):
        return None
    if around is not None and best in (lo, hi) and 0 < best < 2 * m:
        return None
    return float((best - m) * step_s), float(normalised[best])


class OffsetRefinement:
    """The offset below one grid step: minimises, over the offset, the residual of the
    OptiTrack speed against the affinely scaled IMU speed read at the shifted times.

    The IMU side is read from its speed averaged over IMU sample periods: the speed of
    linearly interpolated noisy positions is noisier at sample instants than between them,
    which made the cost ripple with the IMU period and pulled the refined offset onto that
    ripple (by up to 6 ms on slow motion).
    """

    def __init__(
        self,
        imu: Mapping[str, Track],
        optitrack: Mapping[str, Track],
        speeds: Sequence[JointSpeeds],
        *,
        step_s: float,
        smoothing_s: float,
        gap_limit_s: float,
    ) -> None:
        self.optitrack = optitrack
        self.joints = [s.joint for s in speeds]
        self.step_s = step_s
        self.imu_speed = {
            j: period_averaged_speed(imu[j], smoothing_s, gap_limit_s) for j in self.joints
        }
        # each joint's OptiTrack grid and speed (the coarse step's): windows slice them
        self._grids = {s.joint: s.optitrack_t_s for s in speeds}
        self._speeds = {s.joint: s.optitrack_m_s for s in speeds}

    def costs(self, window: Window | None) -> Callable[[FloatArray], FloatArray]:
        """The cost over the OptiTrack samples in ``window`` (all when None), for an array of
        offsets at once: per joint the residual of the least-squares affine fit, in closed form
        from sums, relative to the OptiTrack speed's variance; averaged over the samples."""
        samples = []
        for j in self.joints:
            t, y = self._grids[j], self._speeds[j]
            if window is not None:  # the grid is increasing: the times in [window) are a slice
                a, b = np.searchsorted(t, window)
                t, y = t[a:b], y[a:b]
            # A strided subset keeps the cost bounded on long recordings; the grid stays dense
            # enough (every n-th step, not a coarser filter) for the sub-sample refinement.
            every = max(1, t.shape[0] // REFINE_MAX_POINTS)
            y = y[::every]
            samples.append((j, t[::every], y, bool(np.isfinite(y).all())))

        def costs(offsets_s: FloatArray) -> FloatArray:
            offsets = np.asarray(offsets_s, dtype=np.float64).reshape(-1)
            total = np.zeros(offsets.shape[0])
            count = np.zeros(offsets.shape[0])
            for j, t, y, y_complete in samples:
                x = self.imu_speed[j](t[None, :] - offsets[:, None])
                yy = np.broadcast_to(y, x.shape)
                if y_complete and np.isfinite(x).all():  # no gap on either side: no masks
                    n = np.full(offsets.shape[0], float(y.shape[0]))
                else:
                    ok = np.isfinite(x) & np.isfinite(y)[None, :]
                    x, yy = np.where(ok, x, 0.0), np.where(ok, yy, 0.0)
                    n = ok.sum(axis=1).astype(np.float64)
                safe = np.maximum(n, 1.0)
                sx, sy = x.sum(axis=1), yy.sum(axis=1)
                cxx = np.einsum('ij,ij->i', x, x) - sx * sx / safe
                cxy = np.einsum('ij,ij->i', x, yy) - sx * sy / safe
                cyy = np.einsum('ij,ij->i', yy, yy) - sy * sy / safe
                with np.errstate(invalid='ignore', divide='ignore'):
                    ssr = cyy - np.where(cxx > 0, cxy * cxy / cxx, 0.0)
                    part = n * np.clip(ssr, 0.0, None) / np.maximum(cyy, 1e-300)
                use = n >= 10
                total += np.where(use, part, 0.0)
                count += np.where(use, n, 0.0)
            with np.errstate(invalid='ignore', divide='ignore'):
                return np.where(count > 0, total / count, np.inf)

        return costs

    def cost(self, window: Window | None) -> Callable[[float], float]:
        """``costs`` for one offset at a time."""
        costs = self.costs(window)
        return lambda offset_s: float(costs(np.array([offset_s]))[0])

    def refine(self, center_s: float, window: Window | None, half_steps: int = 2) -> float:
        """A scan of +-``half_steps`` grid steps around ``center_s`` first (the cost need not
        be unimodal that wide), then parabolic steps within one scan spacing of the best."""
        found = self.refine_checked(center_s, window, half_steps, edge_ok=True)
        assert found is not None
        return found[0]

    def refine_checked(
        self, center_s: float, window: Window | None, half_steps: int, edge_ok: bool
    ) -> tuple[float, float] | None:
        """``refine`` and the cost at the offset; None when the scan's best is at its edge and
        ``edge_ok`` is False (the minimum lies outside: not resolved)."""
        costs = self.costs(window)
        spacing = self.step_s / 2.0
        scan = center_s + spacing * np.arange(-2 * half_steps, 2 * half_steps + 1, dtype=float)
        i = int(np.argmin(costs(scan)))
        if not edge_ok and i in (0, scan.shape[0] - 1):
            return None
        best = float(scan[i])
        # The cost of noisy speeds ripples at sub-millisecond scale, and successive parabolic
        # interpolation locked onto a ripple (2.4 ms off on a 60-s session with 0.5 mm of
        # IMU-side white noise): a least-squares parabola through costs across the best scan
        # point's +-spacing finds the minimum of the cost's shape instead (0.4 ms there).
        xs = spacing * np.linspace(-1.0, 1.0, PARABOLA_POINTS)
        c2, c1, _ = np.polyfit(xs, costs(best + xs), 2)
        if c2 > 0 and abs(c1 / (2.0 * c2)) <= spacing:
            offset = best - c1 / (2.0 * c2)
        else:  # not convex there: the cost's own minimum
            cost = self.cost(window)
            offset = parabolic_minimum(cost, best - spacing, best + spacing, tolerance=1e-5)
        return offset, float(costs(np.array([offset]))[0])


def xcorr(
    imu: Mapping[str, Track],
    optitrack: Mapping[str, Track],
    options: TemporalConfig,
    gap_limit_s: float,
) -> TimeAlignment:
    """Offset (and, with ``options.estimate_skew``, skew) from the joint speeds."""
    joints = [j for j in imu if j in optitrack]
    h = options.smoothing_s
    step = grid_step(imu, optitrack, joints, h)
    found = [
        joint_speeds(j, imu[j], optitrack[j], step_s=step, smoothing_s=h, gap_s=gap_limit_s)
        for j in joints
    ]
    speeds = [s for s in found if s is not None]
    used = [s.joint for s in speeds]
    if not speeds:
        raise DegenerateSignalError(
            'xcorr time alignment: no joint moves enough on both sides (speed std below '
            f'{MIN_SPEED_STD_M_S:g} m/s or too few samples); the time offset is not '
            'observable. Use temporal method none, or record motion.'
        )
    peak = coarse_peak(speeds, step, options.max_offset_s, None)
    if peak is None:
        raise DegenerateSignalError(
            f'xcorr time alignment: the streams do not overlap within +-{options.max_offset_s:g} s'
        )
    coarse, correlation = peak
    sharpness = speed_sharpness(speeds, step, options.max_offset_s)
    check_temporal(sharpness, options.min_peak_sharpness, 'all session')
    refinement = OffsetRefinement(
        imu, optitrack, speeds, step_s=step, smoothing_s=h, gap_limit_s=gap_limit_s
    )
    reference_t_s = min(imu[j].start_s for j in joints)
    clock, note = windowed_offsets(speeds, refinement, options, reference_t_s, coarse)
    offset, offset_std = clock.offset_s, clock.offset_std_s
    if not clock.skew:  # one offset refined over the whole overlap, checked against the windows
        offset = refinement.refine(coarse, None)
        apart = abs(offset - clock.offset_s)
        if clock.windows_used >= MIN_CHECK_WINDOWS and apart > 3.0 * clock.mean_std_s:
            note = '; '.join(
                [
                    *([note] if note else []),
                    f'the whole-session offset ({offset * 1e3:.3f} ms) disagreed with the '
                    f'{clock.windows_used} windows ({clock.offset_s * 1e3:.3f} +- '
                    f'{clock.mean_std_s * 1e3:.3f} ms): their mean is used, the difference '
                    'counted in its uncertainty',
                ]
            )
            offset, offset_std = clock.offset_s, float(np.hypot(offset_std, apart))
    return TimeAlignment(
        'xcorr',
        offset,
        clock.skew,
        reference_t_s,
        tuple(used),
        correlation,
        note,
        offset_std_s=offset_std,
        skew_std=clock.skew_std,
        peak_sharpness=sharpness.value,
    )


def grid_step(
    imu: Mapping[str, Track], optitrack: Mapping[str, Track], joints: Sequence[str], h: float
) -> float:
    """Grid of the coarse correlation: the faster stream's period, but no finer than half the
    speed filter's half window (the filtered speed has no detail below that); the continuous
    refinement then searches +-2 grid steps around the peak."""
    return max(
        1e-3,
        0.5 * h,
        min(min(imu[j].median_period_s(), optitrack[j].median_period_s()) for j in joints),
    )


def speed_sharpness(
    speeds: Sequence[JointSpeeds], step_s: float, max_offset_s: float
) -> PeakSharpness:
    """``observability.peak_sharpness`` of the joints' z-scored speeds, both sides read on one
    grid over their overlap (+-max_offset_s searched, misaligned windows a guard beyond)."""
    start = max(max(s.imu_t_s[0], s.optitrack_t_s[0]) for s in speeds)
    end = min(min(s.imu_t_s[-1], s.optitrack_t_s[-1]) for s in speeds)
    t = grid(start, end, step_s)

    def on_grid(times: FloatArray, z: FloatArray, defined: FloatArray) -> FloatArray:
        values = np.interp(t, times, z)
        return np.where(np.interp(t, times, defined) > 0.999, values, np.nan)

    signals = [
        (
            on_grid(s.imu_t_s, s.imu_z, s.imu_defined),
            on_grid(s.optitrack_t_s, s.optitrack_z, s.optitrack_defined),
        )
        for s in speeds
    ]
    max_lag = int(np.ceil(max_offset_s / step_s))
    return peak_sharpness(signals, max_lag, int(np.ceil(SHARPNESS_GUARD_S / step_s)))


def windowed_offsets(
    speeds: Sequence[JointSpeeds],
    refinement: OffsetRefinement,
    options: TemporalConfig,
    reference_t_s: float,
    coarse_s: float,
) -> tuple[ClockFit, str]:
    """The clock (offset at ``reference_t_s`` with its standard error, skew when asked for and
    real) from offsets found window by window, and the note to report."""
    optitrack = refinement.optitrack
    o_start = min(optitrack[j].start_s for j in refinement.joints)
    span = max(optitrack[j].end_s for j in refinement.joints) - o_start
    length = min(options.skew_window_s, max(MIN_WINDOW_S, span / MIN_WINDOWS))
    n_windows = int(np.clip(span // length, 1, MAX_WINDOWS))
    edges = o_start + span * np.arange(n_windows + 1) / n_windows
    # a window's offset is searched within what a plausible skew drifts from the session's
    around = (coarse_s, options.max_skew * span + WINDOW_MARGIN_S)
    centres, offsets, misfits = [], [], []
    for a, b in itertools.pairwise(edges):
        local = coarse_peak(speeds, refinement.step_s, options.max_offset_s, (a, b), around)
        if local is None:
            continue
        found = refinement.refine_checked(local[0], (a, b), half_steps=1, edge_ok=False)
        if found is None:
            continue
        centres.append(0.5 * (a + b) - local[0])  # on the IMU clock
        offsets.append(found[0])
        misfits.append(found[1])
    if not offsets:
        raise DegenerateSignalError(
            f'xcorr time alignment: none of {n_windows} windows of {length:.1f} s resolved an '
            "offset near the whole session's; the time offset is not observable window by "
            'window. Record distinct motion, or use temporal method none.'
        )
    misfit = np.asarray(misfits)
    keep = misfit <= WINDOW_MISFIT * float(np.median(misfit))
    clock = fit_clock(
        np.asarray(centres)[keep],
        np.asarray(offsets)[keep],
        reference_t_s,
        options.max_skew,
        options.estimate_skew,
    )
    notes = [clock.note] if clock.note else []
    resolved = int(np.count_nonzero(keep)) - clock.windows_rejected
    if resolved < n_windows // 2:
        notes.append(
            f'only {resolved} of {n_windows} windows of {length:.1f} s gave a consistent offset '
            '(the arm moved little or alike in the others)'
        )
    return clock, '; '.join(notes)
