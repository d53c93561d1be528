"""Joint position tracks from a rosbag2: either ``/arm/<joint>/pose`` topics, or raw
``/<segment>/imu/data`` put through the kinematics offline; OptiTrack rigid-body topics or a
Motive CSV export for the reference side. The bag is read once for all topics it needs.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from arm_tracking.bagio import BagError, ImuSeries, PoseSeries, list_topics, read_bag
from arm_tracking.bagio.bag import Progress
from arm_tracking.evaluation.config import EvaluationConfig
from arm_tracking.evaluation.errors import EvaluationError
from arm_tracking.evaluation.resample import interpolate_orientations, interpolate_positions
from arm_tracking.evaluation.tracks import Track

FloatArray = NDArray[np.float64]
NS = 1e-9


def _seconds(stamp_ns: NDArray[np.int64]) -> FloatArray:
    return np.asarray(stamp_ns, dtype=np.float64) * NS


@dataclass
class Inputs:
    estimate: dict[str, Track]
    reference: dict[str, Track]
    source_kind: str  # 'pose' or 'imu'
    notes: list[str] = field(default_factory=list)


def load_inputs(bag: Path, config: EvaluationConfig, progress: Progress | None = None) -> Inputs:
    """Read what ``config`` asks for from ``bag``; EvaluationError lists the bag's topics."""
    try:
        topics = list_topics(bag)
    except BagError as exc:
        raise EvaluationError(str(exc)) from exc
    kind = _estimate_kind(bag, topics, config)
    needed: list[str] = []
    if kind == 'pose':
        needed += [m.estimate for m in config.joints.values()]
    else:
        needed += list(config.kinematics.imu_topics.values())
    csv_refs = {j: m.reference for j, m in config.joints.items() if m.reference.startswith('csv:')}
    marker_refs = {
        j: _marker_id(j, m.reference)
        for j, m in config.joints.items()
        if m.reference.startswith('marker:')
    }
    for joint, m in config.joints.items():
        if joint not in csv_refs and joint not in marker_refs:
            needed.append(m.reference)
    _require(bag, topics, needed + ([config.markers_topic] if marker_refs else []))
    if csv_refs and config.reference_csv is None:
        raise EvaluationError('joints use csv: references but reference_csv is not set')
    try:
        series = read_bag(bag, needed, progress=progress)
    except BagError as exc:
        raise EvaluationError(str(exc)) from exc
    notes: list[str] = []
    if kind == 'pose':
        estimate = {
            j: _pose_track(series[m.estimate], m.estimate) for j, m in config.joints.items()
        }
    else:
        imu = {s: series[t] for s, t in config.kinematics.imu_topics.items()}
        estimate, note = imu_joint_tracks(imu, config, list(config.joints))
        notes.append(note)
    reference = {
        j: _pose_track(series[m.reference], m.reference)
        for j, m in config.joints.items()
        if j not in csv_refs and j not in marker_refs
    }
    del series
    if marker_refs:
        from arm_tracking.bagio.markers import read_marker_tracks

        try:
            markers = read_marker_tracks(bag, config.markers_topic, marker_refs.values())
        except BagError as exc:
            raise EvaluationError(str(exc)) from exc
        for j, marker_id in marker_refs.items():
            name = f'{config.markers_topic} marker {marker_id}'
            reference[j] = _pose_track(markers[marker_id], name)
    if csv_refs:
        reference.update(_csv_tracks(config, csv_refs, estimate))
        notes.append(
            f'reference from Motive CSV {config.reference_csv}: take time 0 placed at the first '
            'IMU-side stamp; use temporal xcorr with a large enough max_offset_s'
        )
    return Inputs(estimate, reference, kind, notes)


def _marker_id(joint: str, reference: str) -> int:
    try:
        return int(reference.removeprefix('marker:'), 0)
    except ValueError as exc:
        raise EvaluationError(
            f'joints.{joint}.reference {reference!r}: expected marker:<NatNet marker id>'
        ) from exc


def _estimate_kind(bag: Path, topics: Mapping[str, str], config: EvaluationConfig) -> str:
    if config.estimate_source != 'auto':
        return config.estimate_source
    if all(m.estimate in topics for m in config.joints.values()):
        return 'pose'
    if all(t in topics for t in config.kinematics.imu_topics.values()):
        return 'imu'
    wanted = [m.estimate for m in config.joints.values()]
    raw = list(config.kinematics.imu_topics.values())
    raise EvaluationError(
        f'{bag}: neither the joint pose topics ({", ".join(wanted)}) nor the raw IMU topics '
        f'({", ".join(raw)}) are all in the bag; it has: {_listing(topics)}'
    )


def _listing(topics: Mapping[str, str]) -> str:
    return ', '.join(f'{t} ({ty})' for t, ty in sorted(topics.items())) or 'no topics'


def _require(bag: Path, topics: Mapping[str, str], needed: list[str]) -> None:
    missing = [t for t in dict.fromkeys(needed) if t not in topics]
    if missing:
        raise EvaluationError(
            f'{bag}: missing topic(s) {", ".join(missing)}; the bag has: {_listing(topics)}'
        )


def _pose_track(series: object, topic: str) -> Track:
    if not isinstance(series, PoseSeries):
        raise EvaluationError(f'{topic}: expected geometry_msgs/msg/PoseStamped')
    return Track.cleaned(_seconds(series.stamp_ns), series.position_m, topic)


def imu_joint_tracks(
    imu: Mapping[str, object], config: EvaluationConfig, joints: list[str]
) -> tuple[dict[str, Track], str]:
    """Joint positions in arm_base from raw IMU orientations (kinematics contract API).

    The segments' streams are slerped onto the upper arm's stamps (never across a gap). The
    N-pose calibration uses ``kinematics.calibration_window_s`` relative to the first stamp.
    """
    from arm_tracking.kinematics import ArmModel, Calibration, CalibrationError, joint_positions

    series: dict[str, ImuSeries] = {}
    for segment, s in imu.items():
        if not isinstance(s, ImuSeries):
            raise EvaluationError(f'{segment}: expected sensor_msgs/msg/Imu')
        if len(s) < config.min_samples:
            raise EvaluationError(
                f'too few samples: {config.kinematics.imu_topics[segment]} has {len(s)}, need '
                f'{config.min_samples}'
            )
        series[segment] = s
    base = 'upper_arm' if 'upper_arm' in series else next(iter(series))
    t = _seconds(np.unique(series[base].stamp_ns))
    orientations: dict[str, FloatArray] = {}
    rates: dict[str, FloatArray] = {}
    valid = np.ones(t.shape[0], dtype=bool)
    for segment, s in series.items():
        ts = _seconds(s.stamp_ns)
        q_s, w_s = s.orientation_xyzw, s.angular_velocity_rad_s
        if not np.all(np.diff(ts) > 0):  # unsorted or repeated stamps (copies only then)
            order = np.argsort(s.stamp_ns, kind='stable')
            ts = ts[order]
            keep = np.ones(ts.shape[0], dtype=bool)
            keep[1:] = np.diff(ts) > 0
            ts, q_s, w_s = ts[keep], q_s[order][keep], w_s[order][keep]
        if np.array_equal(ts, t):  # sampled together (one clock): nothing to interpolate
            q, w = q_s, w_s
            ok = np.all(np.isfinite(q), axis=1)
        else:
            q, ok = interpolate_orientations(ts, q_s, t, config.gap_limit_s)
            w = interpolate_positions(ts, w_s, t, config.gap_limit_s)
        orientations[segment] = q
        rates[segment] = w
        valid &= ok
    a, b = config.kinematics.calibration_window_s
    window = valid & (t >= t[0] + a) & (t <= t[0] + b)
    if np.count_nonzero(window) < 2:
        raise EvaluationError(
            f'calibration window {a:g}..{b:g} s after the first IMU stamp holds '
            f'{np.count_nonzero(window)} complete samples; set kinematics.calibration_window_s'
        )
    try:
        calibration = Calibration.from_npose(
            {s: q[window] for s, q in orientations.items()},
            {s: w[window] for s, w in rates.items()},
            max_rate_rad_s=config.kinematics.max_calibration_rate_rad_s,
        )
    except CalibrationError as exc:
        raise EvaluationError(f'N-pose calibration failed: {exc}') from exc
    segments = calibration.segment_orientations({s: q[valid] for s, q in orientations.items()})
    del orientations, rates
    m = config.model
    model = ArmModel(m.upper_arm_length_m, m.forearm_length_m, m.hand_length_m, m.side)
    positions = joint_positions(model, segments, config.kinematics.mode)
    unknown = [j for j in joints if j not in positions]
    if unknown:
        raise EvaluationError(
            f'joints {unknown} are not computed by the kinematics (have {sorted(positions)})'
        )
    tv = t[valid]
    tracks = {j: Track.cleaned(tv, positions[j], f'kinematics:{j}') for j in joints}
    note = (
        f'IMU-side positions computed offline ({config.kinematics.mode} kinematics, '
        f'calibration window {a:g}..{b:g} s): {calibration.summary()}'
    )
    return tracks, note


def _csv_tracks(
    config: EvaluationConfig, refs: Mapping[str, str], estimate: Mapping[str, Track]
) -> dict[str, Track]:
    from arm_tracking.evaluation.motive_csv import read_motive_csv

    assert config.reference_csv is not None
    csv = read_motive_csv(Path(config.reference_csv))
    start = min(t.start_s for t in estimate.values())
    out = {}
    for joint, ref in refs.items():
        body = ref.removeprefix('csv:')
        if body not in csv.positions_m:
            raise EvaluationError(
                f'{config.reference_csv}: no rigid body {body!r}; it has '
                f'{", ".join(sorted(csv.positions_m))}'
            )
        out[joint] = Track.cleaned(
            np.asarray(csv.t_s + start, dtype=np.float64), csv.positions_m[body], f'csv:{body}'
        )
    return out
