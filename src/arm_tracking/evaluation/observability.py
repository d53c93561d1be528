"""Can the data determine what was asked? Checked before a transform or an offset is reported.

Spatial (every method): the IMU-side points used for the fit, pooled over joints and time,
must spread across a plane. The singular values of the centred, weight-normalised cloud (RMS
extent along its principal axes, ``moments.spread``) are compared with the residual noise of
the fit (per-axis RMS, divided by the fitted scale: in IMU-side metres like the extents, and
infinite when a degenerate fit shrinks the scale to nothing). The rotation about the first axis
is determined by the extent across it, so the second singular value must exceed
``min_spread_to_noise`` times the noise. A planar
cloud (sagittal-plane exercises) determines the rotation (the determinant correction of
Umeyama's SVD excludes the mirror image) and passes; so does one frame of a bent arm for the
three-point method. A straight or still arm does not.

Temporal (every method but none): the correlation peak of the joint speeds must stand out from
what the same signals reach when misaligned on purpose. On a common grid over the overlap, the
circular cross-correlation gives every shift at once; the peak within +-max_offset is compared
with the peaks of the other windows of 2 max_offset width (overlapping by half), shifted at
least max_offset plus a guard (the motion's own correlation time) away:
``peak_sharpness`` = (peak - their mean) / their standard deviation. A still arm (speeds that
are noise) gives about 0 (3 or more in about 2 % of 20-s still sessions, fewer on longer ones);
distinct motion gives 3 to 30 on 20 s and grows with the length; motion so periodic that other
shifts fit as well gives a small value too. A session too short for three such windows cannot
be judged and is refused.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_tracking.evaluation.errors import DegenerateGeometryError, DegenerateSignalError
from arm_tracking.evaluation.spatial import moments as mo
from arm_tracking.evaluation.temporal.signals import circular_cross_correlation, zscore

FloatArray = NDArray[np.float64]

DEFAULT_MIN_SPREAD_TO_NOISE = 5.0
DEFAULT_MIN_PEAK_SHARPNESS = 3.0
SHARPNESS_GUARD_S = 0.5  # beyond the search range: the motion's own correlation time
NOISE_FLOOR_M = 1e-12  # noise-free (synthetic) data: rounding
LARGE_SPREAD_M = 0.05  # joints that spread this much did move: a refusal blames the residual
MIN_OVERLAP = 0.25  # lags whose overlap is below this share of the largest are not compared


@dataclass(frozen=True)
class Conditioning:
    singular_values_m: FloatArray  # (3,) RMS extents, largest first
    noise_m: float  # per-axis RMS residual of the fit, in IMU-side metres (over the scale)

    @property
    def ratio(self) -> float:
        """Second singular value over the noise."""
        return float(self.singular_values_m[1] / max(self.noise_m, NOISE_FLOOR_M))


def conditioning(fit: mo.Moments, sim: mo.BatchSim3) -> Conditioning:
    """Singular values of the (pooled) IMU-side fit cloud and its residual noise under ``sim``."""
    total = fit.with_data(fit.data.reshape(-1, mo.WIDTH).sum(axis=0))
    scale = abs(float(sim.scale))
    residual = float(mo.residual_rms(total, sim))
    return Conditioning(mo.spread(total), residual / scale if scale > 0 else float('inf'))


def check_spatial(c: Conditioning, min_ratio: float, where: str) -> None:
    """DegenerateGeometryError naming what is not observable ``where`` ('all session', 'in the
    fit window 0-2.5 s', ...)."""
    s, noise = c.singular_values_m, max(c.noise_m, NOISE_FLOOR_M)
    numbers = (
        f'RMS extent of the IMU-side joint positions along their principal axes '
        f'{s[0] * 1e3:.1f} / {s[1] * 1e3:.1f} / {s[2] * 1e3:.1f} mm against a residual noise of '
        f'{c.noise_m * 1e3:.2f} mm; needs the second above {min_ratio:g}x the noise '
        '(spatial.min_spread_to_noise)'
    )
    if not s[0] >= min_ratio * noise:
        if s[0] >= LARGE_SPREAD_M:  # they spread; the residual is the problem
            raise DegenerateGeometryError(
                f"the fit leaves a residual as large as the joints' spread {where}: the "
                f'transform is not determined ({numbers}). The time alignment or the tracking is '
                'far off: check the offset, the topics mapped to each joint and the IMU-side '
                'calibration.'
            )
        raise DegenerateGeometryError(
            f'the joints did not spread {where}: the transform is not observable ({numbers}). '
            'Record motion of the arm.'
        )
    if not s[1] >= min_ratio * noise:
        raise DegenerateGeometryError(
            f'the joints were collinear {where}: rotation about the arm axis is not observable '
            f'({numbers}). Record motion, or a pose with the elbow bent.'
        )


@dataclass(frozen=True)
class PeakSharpness:
    value: float  # (peak - mean of the misaligned peaks) / their std; nan: cannot judge
    peak_lag: int  # grid steps the IMU side is shifted at the peak (t_optitrack - t_imu)
    windows: int  # misaligned windows compared


def peak_sharpness(
    signals: Sequence[tuple[FloatArray, FloatArray]],
    max_lag: int,
    guard: int,
) -> PeakSharpness:
    """Sharpness of the correlation peak of (imu, reference) signal pairs sampled on one common
    grid (NaN where undefined), searched over +-``max_lag`` steps; misaligned windows start
    ``max_lag + guard`` steps away. c[k] = sum_n z_ref[n] z_imu[n - k] / overlap, circular."""
    n = max((a.shape[0] for a, _ in signals), default=0)
    score, count = np.zeros(n), np.zeros(n)
    for imu, ref in signals:
        zi, zr = zscore(imu), zscore(ref)
        if zi is None or zr is None:
            continue
        mi, mr = np.isfinite(imu).astype(float), np.isfinite(ref).astype(float)
        score += circular_cross_correlation(zr, zi)
        count += circular_cross_correlation(mr, mi)
    if n == 0 or not np.any(count > 0.5):
        return PeakSharpness(float('nan'), 0, 0)
    with np.errstate(invalid='ignore', divide='ignore'):
        c = np.where(count >= MIN_OVERLAP * float(count.max()), score / count, -np.inf)
    lags = np.arange(n)
    lags = np.where(lags > n // 2, lags - n, lags)
    inside = np.abs(lags) <= max_lag
    best = int(np.flatnonzero(inside)[np.argmax(c[inside])])
    width = 2 * max_lag + 1
    first, last = max_lag + guard, n - max_lag - guard  # misaligned window starts, circularly
    stride = max(1, (width + 1) // 2)  # windows overlapping by half: twice as many to compare
    peaks = [float(np.max(c[k : k + width])) for k in range(first, last - width + 1, stride)]
    peaks = [p for p in peaks if np.isfinite(p)]
    if len(peaks) < 3 or not np.isfinite(c[best]):
        return PeakSharpness(float('nan'), int(lags[best]), len(peaks))
    null = np.asarray(peaks)
    sd = float(np.std(null, ddof=1))
    value = (float(c[best]) - float(null.mean())) / sd if sd > 0 else float('nan')
    return PeakSharpness(value, int(lags[best]), len(peaks))


def check_temporal(sharpness: PeakSharpness, min_sharpness: float, where: str) -> None:
    """DegenerateSignalError when the peak does not stand out ``where``."""
    if sharpness.value >= min_sharpness:
        return
    if not np.isfinite(sharpness.value):
        value = (
            f'cannot be judged: the overlap holds {sharpness.windows} windows of misalignment to '
            'compare with, needs 3'
        )
    else:
        value = f'{sharpness.value:.1f} against {sharpness.windows} misaligned windows'
    raise DegenerateSignalError(
        f'time alignment: the correlation peak of the joint speeds does not stand out from its '
        f'noise {where} (peak sharpness {value}; needs {min_sharpness:g}, '
        'temporal.min_peak_sharpness): the time offset is not observable, the arm hardly moved, '
        'moved too periodically or too briefly. Record distinct motion, or use temporal method '
        'none if the stamps share a clock.'
    )
