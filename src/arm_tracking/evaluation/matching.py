"""Matching the two sides in time: the IMU-side positions interpolated at the OptiTrack sample
times under a time alignment (never across a gap; the OptiTrack samples are never interpolated),
and which samples the transform is fitted on and which are scored (``fit_window_s``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from arm_tracking.evaluation.errors import EvaluationError
from arm_tracking.timeseries import Track, interpolate_positions

if TYPE_CHECKING:
    from arm_tracking.evaluation.config import EvaluationConfig

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class ToImu(Protocol):
    def to_imu(self, t_optitrack_s: FloatArray) -> FloatArray: ...


@dataclass
class Matched:
    """One joint's time-matched samples at the OptiTrack times."""

    t_s: FloatArray  # OptiTrack clock
    estimate: FloatArray  # IMU-side positions (arm_base) at those instants
    reference: FloatArray  # OptiTrack positions
    in_fit: BoolArray  # samples the transform is fitted on
    scored: BoolArray  # samples the errors are scored on


def match(
    est: Mapping[str, Track],
    ref: Mapping[str, Track],
    alignment: ToImu,
    config: EvaluationConfig,
) -> dict[str, Matched]:
    """IMU-side positions interpolated at the OptiTrack times (gaps excluded)."""
    t_start = min(r.start_s for r in ref.values())
    out: dict[str, Matched] = {}
    for j in est:
        t = ref[j].t_s
        p = interpolate_positions(
            est[j].t_s, est[j].position_m, alignment.to_imu(t), config.gap_limit_s
        )
        ok = np.isfinite(p[:, 0] + p[:, 1] + p[:, 2])  # rows with a NaN (a gap) sum to NaN
        q = ref[j].position_m
        if not ok.all():
            t, p, q = t[ok], p[ok], q[ok]
        if config.fit_window_s is None:
            in_fit = np.ones(t.shape[0], dtype=bool)
            scored = in_fit.copy()
        else:
            a, b = config.fit_window_s
            in_fit = (t >= t_start + a) & (t < t_start + b)
            scored = ~in_fit
        out[j] = Matched(t, p, q, in_fit, scored)
    counts = {j: int(np.count_nonzero(m.in_fit)) for j, m in out.items()}
    if sum(counts.values()) < config.min_samples:
        raise EvaluationError(
            f'too few time-matched samples to fit the transform ({counts}); need '
            f'{config.min_samples}: check the time overlap, gap_limit_s and fit_window_s'
        )
    if config.fit_window_s is not None:
        scored_n = sum(int(np.count_nonzero(m.scored)) for m in out.values())
        if scored_n == 0:
            raise EvaluationError(
                f'fit_window_s {config.fit_window_s} covers every sample; nothing left to score'
            )
    return out
