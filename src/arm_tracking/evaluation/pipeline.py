"""The evaluation itself on position tracks: time alignment, matching, spatial fit, errors.

``evaluate_tracks`` takes, per joint, the IMU-side track (arm_base) and the OptiTrack track, and
returns the fitted transforms, per-sample errors and the metrics of docs/architecture.md §5. Errors
are computed at the OptiTrack sample times, where the IMU-side positions are interpolated (never
across a gap); the OptiTrack samples themselves are never interpolated. Every valid sample is
scored: the robust fit's outlier weights shape only the transform. The time offset and the
transform come with their observability checks and uncertainties (issue 12); ``notes`` says what
a reader must know before trusting the numbers, and is metrics.json's ``notes``. With
``relative_to: shoulder`` both sides are first turned into the vectors joint − shoulder
(:mod:`.relative`) and the spatial method fits rotation and scale only (its ``fit_vectors``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from arm_tracking.evaluation.config import EvaluationConfig
from arm_tracking.evaluation.errors import (
    DegenerateGeometryError,
    DegenerateSignalError,
    EvaluationError,
)
from arm_tracking.evaluation.matching import Matched, match
from arm_tracking.evaluation.metrics import SCHEMA, joint_metrics, json_safe
from arm_tracking.evaluation.relative import relative_to_shoulder
from arm_tracking.evaluation.spatial import SPATIAL_METHODS, Similarity
from arm_tracking.evaluation.spatial.fit import SpatialResult
from arm_tracking.evaluation.temporal import TEMPORAL_METHODS, TimeAlignment
from arm_tracking.timeseries import Track, find_gaps, ordered_joints

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass
class JointResult:
    """One joint's matched samples: OptiTrack times, mapped estimate, reference, error."""

    t_s: FloatArray  # OptiTrack clock
    estimate_m: FloatArray  # IMU-side position mapped into the OptiTrack frame
    estimate_arm_base_m: FloatArray  # the same, unmapped (arm_base frame)
    reference_m: FloatArray
    scored: BoolArray  # False for samples of the fit window when scoring on the rest

    @property
    def error_m(self) -> FloatArray:
        return self.estimate_m - self.reference_m


@dataclass
class EvaluationResult:
    metrics: dict[str, Any]
    similarity: Similarity
    time_alignment: TimeAlignment
    joints: dict[str, JointResult]
    notes: list[str] = field(default_factory=list)  # the same list as metrics['notes']
    source: str = ''


def evaluate_tracks(
    estimate: Mapping[str, Track],
    reference: Mapping[str, Track],
    config: EvaluationConfig,
    source: str = '',
) -> EvaluationResult:
    """Align ``estimate`` (arm_base) to ``reference`` (optitrack) in time and space; score it."""
    notes: list[str] = []
    if config.relative_to == 'shoulder':
        estimate, reference = relative_to_shoulder(estimate, reference, config.gap_limit_s)
        notes.append(
            'shoulder-relative: the errors are those of the vectors joint - shoulder (the '
            'shoulder itself is not scored); the spatial fit is rotation and scale only'
        )
    joints = ordered_joints(j for j in estimate if j in reference)
    missing = sorted(set(estimate) ^ set(reference))
    if missing:
        notes.append(f'joints present on one side only, ignored: {", ".join(missing)}')
    if not joints:
        raise EvaluationError('no joint has both an IMU-side and an OptiTrack track')
    for side in (estimate, reference):
        for j in joints:
            _check_track(side[j], config.min_samples)
    t0 = min(reference[j].start_s for j in joints)
    for side in (estimate, reference):
        for j in joints:
            gaps = find_gaps(side[j].t_s, config.gap_limit_s)
            for a, b in gaps[:5]:
                notes.append(
                    f'{side[j].name}: gap of {b - a:.3f} s at {a - t0:.3f} s, not interpolated'
                )
            if len(gaps) > 5:
                notes.append(f'{side[j].name}: {len(gaps) - 5} more gaps')
            if side[j].dropped:
                notes.append(f'{side[j].name}: {side[j].dropped} non-finite/duplicate samples')
    est = {j: estimate[j] for j in joints}
    ref = {j: reference[j] for j in joints}
    _check_overlap(est, ref, config)

    def fit(alignment: TimeAlignment) -> Similarity:
        return _fit(match(est, ref, alignment, config), config, uncertainties=False).similarity

    temporal = TEMPORAL_METHODS[config.temporal.method]
    try:
        alignment = temporal.align(est, ref, config, fit)
    except DegenerateSignalError as exc:
        geometry = _geometry_problem(est, ref, config)
        if geometry is None:
            raise
        raise DegenerateSignalError(f'{exc} Besides, {geometry}') from exc
    if alignment.note:
        notes.append(alignment.note)
    matched = match(est, ref, alignment, config)
    spatial = _fit(matched, config)
    notes += spatial.notes
    similarity = spatial.similarity
    results: dict[str, JointResult] = {}
    for j, m in matched.items():
        results[j] = JointResult(
            m.t_s, similarity.apply(m.estimate), m.estimate, m.reference, m.scored
        )
    metrics = build_metrics(results, spatial, alignment, config.spatial.method, source)
    if config.relative_to != 'none':
        metrics['relative_to'] = config.relative_to
    metrics['notes'] = notes
    return EvaluationResult(metrics, similarity, alignment, results, notes, source)


def build_metrics(
    results: Mapping[str, JointResult],
    spatial: SpatialResult,
    alignment: TimeAlignment,
    spatial_method: str,
    source: str,
) -> dict[str, Any]:
    """The metrics.json content (docs/architecture.md §5) over the scored samples, with the
    uncertainties and checks of issue 12 (None where not estimated: JSON null)."""
    scored_t = [r.t_s[r.scored] for r in results.values()]
    if scored_t and all(np.array_equal(t, scored_t[0]) for t in scored_t[1:]):
        all_t = scored_t[0]  # the joints of one OptiTrack frame share its stamps: no sort
    else:
        all_t = np.unique(np.concatenate(scored_t)) if scored_t else np.zeros(0)
    similarity, u = spatial.similarity, spatial.uncertainty
    joints = {
        j: joint_metrics(r.error_m if r.scored.all() else r.error_m[r.scored])
        for j, r in results.items()
    }
    for j, values in joints.items():
        values['rmse_std'] = json_safe(u.rmse_std.get(j)) if u is not None else None
    return {
        'schema': SCHEMA,
        'source': source,
        'duration_s': float(all_t[-1] - all_t[0]) if all_t.shape[0] else 0.0,
        'samples': int(all_t.shape[0]),
        'temporal': {
            'method': alignment.method,
            'offset_s': float(alignment.offset_s),
            'skew': float(alignment.skew),
            'offset_std_s': json_safe(alignment.offset_std_s),
            'skew_std': json_safe(alignment.skew_std),
            'peak_sharpness': json_safe(alignment.peak_sharpness),
        },
        'spatial': {
            'method': spatial_method,
            'scale': float(similarity.scale),
            'rotation_xyzw': [float(v) for v in similarity.rotation_xyzw()],
            'translation': [float(v) for v in similarity.translation],
            'scale_std': json_safe(u.scale_std) if u is not None else None,
            'rotation_std_deg': json_safe(u.rotation_std_deg) if u is not None else None,
            'translation_std': json_safe([float(v) for v in u.translation_std])
            if u is not None
            else None,
            'rejected': dict(spatial.rejected),
            'conditioning': [float(v) for v in spatial.conditioning.singular_values_m],
            'residual_noise_m': json_safe(spatial.conditioning.noise_m),
            'bootstrap': {'replicates': u.replicates, 'block_windows': u.block_windows}
            if u is not None
            else None,
        },
        'joints': joints,
    }


def _geometry_problem(
    est: Mapping[str, Track], ref: Mapping[str, Track], config: EvaluationConfig
) -> str | None:
    """Why the transform would not be observable either (at the stamps as they are), if so:
    a session the offset cannot be found in is often one whose geometry fails too."""
    stamps = TimeAlignment('none', reference_t_s=min(t.start_s for t in est.values()))
    try:
        _fit(match(est, ref, stamps, config), config, uncertainties=False)
    except DegenerateGeometryError as exc:
        return str(exc)
    except EvaluationError:
        return None
    return None


def _check_track(track: Track, min_samples: int) -> None:
    if len(track) < min_samples:
        raise EvaluationError(
            f'too few samples: {track.name} has {len(track)} valid samples, need at least '
            f'{min_samples} (min_samples)'
        )


def _check_overlap(
    est: Mapping[str, Track], ref: Mapping[str, Track], config: EvaluationConfig
) -> None:
    slack = 0.0 if config.temporal.method == 'none' else config.temporal.max_offset_s
    e0, e1 = min(t.start_s for t in est.values()), max(t.end_s for t in est.values())
    r0, r1 = min(t.start_s for t in ref.values()), max(t.end_s for t in ref.values())
    if not (e1 + slack > r0 and r1 + slack > e0):
        raise EvaluationError(
            f'no time overlap: IMU side covers {e0:.3f} .. {e1:.3f} s, OptiTrack {r0:.3f} .. '
            f'{r1:.3f} s (stamps of different clocks? allowed offset +-{slack:g} s)'
        )


def _fit(
    matched: Mapping[str, Matched], config: EvaluationConfig, uncertainties: bool = True
) -> SpatialResult:
    method = SPATIAL_METHODS[config.spatial.method]
    if config.relative_to == 'shoulder':
        return method.fit_vectors(matched, config, uncertainties)
    return method.fit(matched, config, uncertainties)
