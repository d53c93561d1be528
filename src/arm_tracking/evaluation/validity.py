"""Checks of the inputs before any fit: stamps, lost bodies, impossible jumps, frame ids.

- Stamps: a sample stamped at or before the latest earlier stamp of its stream (a clock stepped
  back, a message sent twice) cannot be placed in time; it is dropped and counted, never sorted
  into place (``monotonic_stamps``).
- Reference samples that are NatNet's lost-body convention (Motive streams an untracked rigid
  body at exactly (0, 0, 0), and many bridges pass it on) or that lie a jump away which no arm can
  make (``max_speed_m_s`` between consecutive samples) are invalid: they leave the fit and the
  error statistics, counted (``valid_reference``). A stream at the origin throughout is taken as
  meant (a reference frame centred on that joint). Only the reference side is checked for the
  origin: the IMU-side shoulder *is* the origin of arm_base.
- Frame ids: every reference must be in one frame and every estimate in one frame, unless the
  config maps a frame into another (``FrameMap``); otherwise the evaluation stops and says which.

The default speed limit is 50 m/s: the fastest human joint motions (a pitcher's hand at ball
release, about 40 m/s) stay below it, while a glitch or a swapped marker jumps faster; slower
outliers are the robust fit's to reject (``robust``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_tracking.bagio import ImuSeries, MagneticFieldSeries, PoseSeries, TopicSeries
from arm_tracking.evaluation.errors import EvaluationError, InputError
from arm_tracking.geometry.vectors import row_norms
from arm_tracking.timeseries import Track

Stamped = PoseSeries | ImuSeries | MagneticFieldSeries  # a stream of stamped samples
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

DEFAULT_MAX_SPEED_M_S = 50.0
JUMP_SLACK_M = 0.02  # noise allowance on top of speed x time between consecutive samples


@dataclass(frozen=True)
class StampCheck:
    keep: BoolArray
    backwards: int  # stamped before the latest earlier stamp
    repeated: int  # stamped equal to it

    @property
    def dropped(self) -> int:
        return self.backwards + self.repeated

    def note(self, name: str) -> str:
        parts = []
        if self.backwards:
            parts.append(f'{self.backwards} stamped before an earlier sample')
        if self.repeated:
            parts.append(f'{self.repeated} with a repeated stamp')
        return f'{name}: {" and ".join(parts)} dropped (stamps must rise)' if parts else ''


def monotonic_stamps(stamps: NDArray[np.int64] | FloatArray) -> StampCheck:
    """Keep the samples (in storage order) whose stamp exceeds every earlier stamp."""
    t = np.asarray(stamps)
    keep = np.ones(t.shape[0], dtype=bool)
    if t.shape[0] < 2:
        return StampCheck(keep, 0, 0)
    latest = np.maximum.accumulate(t)[:-1]
    later = t[1:]
    keep[1:] = later > latest
    backwards = int(np.count_nonzero(later < latest))
    repeated = int(np.count_nonzero(later == latest))
    return StampCheck(keep, backwards, repeated)


@dataclass(frozen=True)
class ReferenceCheck:
    keep: BoolArray
    at_origin: int  # NatNet's lost-body convention
    jumps: int  # samples a jump no arm can make away from the valid ones
    max_speed_m_s: float

    @property
    def dropped(self) -> int:
        return self.at_origin + self.jumps

    def note(self, name: str) -> str:
        parts = []
        if self.at_origin:
            parts.append(
                f'{self.at_origin} at exactly (0, 0, 0) (the lost-body convention) dropped as '
                'missing'
            )
        if self.jumps:
            parts.append(
                f'{self.jumps} beyond a jump faster than {self.max_speed_m_s:g} m/s (no arm '
                'moves so) dropped as invalid'
            )
        return f'{name}: {"; ".join(parts)}' if parts else ''


def valid_reference(
    t_s: FloatArray,
    position_m: FloatArray,
    max_speed_m_s: float = DEFAULT_MAX_SPEED_M_S,
    slack_m: float = JUMP_SLACK_M,
) -> ReferenceCheck:
    """Which reference samples (strictly increasing ``t_s``) are valid.

    The stream is cut wherever two consecutive samples are further apart than ``max_speed_m_s``
    times their time step plus ``slack_m``. The longest piece is taken as valid; walking away from
    it in both directions, a piece is valid when its near end is reachable from the last valid
    sample at that speed (so a glitch is dropped and the motion after it kept, whatever the gap).
    """
    t = np.asarray(t_s, dtype=np.float64)
    p = np.asarray(position_m, dtype=np.float64)
    zero = p == 0.0
    origin = zero[:, 0] & zero[:, 1] & zero[:, 2]  # a row-wise all() over 3 columns is slow
    if np.all(origin):  # a stream at the origin throughout is meant so (a frame centred there)
        origin = np.zeros_like(origin)
    keep = ~origin
    index = np.flatnonzero(keep)
    jumps = 0
    if index.shape[0] > 1:
        tt, pp = (t, p) if index.shape[0] == t.shape[0] else (t[index], p[index])

        def reachable(a: int, b: int) -> bool:
            distance = float(np.linalg.norm(pp[b] - pp[a]))
            return distance <= max_speed_m_s * abs(float(tt[b] - tt[a])) + slack_m

        step = row_norms(np.diff(pp, axis=0))
        cuts = np.flatnonzero(step > max_speed_m_s * np.diff(tt) + slack_m) + 1
        if cuts.shape[0]:
            starts = np.r_[0, cuts]
            ends = np.r_[cuts, index.shape[0]]  # exclusive
            anchor = int(np.argmax(ends - starts))
            valid = np.zeros(starts.shape[0], dtype=bool)
            valid[anchor] = True
            last = int(ends[anchor] - 1)
            for k in range(anchor + 1, starts.shape[0]):
                if reachable(last, int(starts[k])):
                    valid[k], last = True, int(ends[k] - 1)
            first = int(starts[anchor])
            for k in range(anchor - 1, -1, -1):
                if reachable(int(ends[k] - 1), first):
                    valid[k], first = True, int(starts[k])
            inside = np.repeat(valid, ends - starts)
            jumps = int(np.count_nonzero(~inside))
            keep[index[~inside]] = False
    return ReferenceCheck(keep, int(np.count_nonzero(origin)), jumps, max_speed_m_s)


@dataclass(frozen=True)
class FrameMapping:
    """Positions in frame ``source`` expressed in ``into``: p_into = R p_source + t."""

    into: str
    rotation_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    translation_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def apply(self, points: FloatArray) -> FloatArray:
        from arm_tracking.geometry.quaternion import to_matrix

        rotation = to_matrix(np.asarray(self.rotation_xyzw, dtype=np.float64))
        return np.asarray(points @ rotation.T + np.asarray(self.translation_m))


FrameMap = Mapping[str, FrameMapping]


def resolve_frames(
    side: str, frames: Mapping[str, str], frame_map: FrameMap
) -> tuple[str, dict[str, FrameMapping], list[str]]:
    """The one frame of ``side``'s streams (stream name -> frame_id), the mappings to apply
    (stream name -> mapping) and notes; EvaluationError when frames differ and are not mapped.

    Streams without a frame id (a CSV export) are taken to be in the common frame, with a note.
    """
    mapped: dict[str, FrameMapping] = {}
    final: dict[str, str] = {}
    notes: list[str] = []
    for name, frame in frames.items():
        if frame in frame_map:
            mapped[name] = frame_map[frame]
            final[name] = frame_map[frame].into
            notes.append(f'{name}: frame {frame!r} mapped into {frame_map[frame].into!r} (config)')
        elif frame:
            final[name] = frame
    distinct = sorted(set(final.values()))
    if len(distinct) > 1:
        counts = {f: sum(1 for v in final.values() if v == f) for f in distinct}
        common = max(distinct, key=lambda f: counts[f])
        odd = [n for n in final if final[n] != common]
        raise EvaluationError(
            f'{side} streams are in different frames: '
            f'{", ".join(f"{n} is in {final[n]!r}" for n in odd)}, the others in {common!r}; '
            'positions in different frames cannot share one transform. If the frames are related '
            f'by a fixed transform, say so in the config: frames: {{{final[odd[0]]}: {{into: '
            f'{common}, rotation_xyzw: [x, y, z, w], translation_m: [x, y, z]}}}}'
        )
    unknown = [n for n in frames if n not in final]
    if unknown and distinct:
        notes.append(
            f'{", ".join(unknown)}: no frame id; taken to be in {distinct[0]!r} like the others'
        )
    return (distinct[0] if distinct else ''), mapped, notes


def frame_map_from_config(raw: object, where: str) -> dict[str, FrameMapping]:
    """``frames: {<frame_id>: {into: <frame_id>, rotation_xyzw: [...], translation_m: [...]}}``."""
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise InputError(f'{where}: frames must map frame_id -> {{into, rotation_xyzw, ...}}')
    out: dict[str, FrameMapping] = {}
    for frame, spec in raw.items():
        if not isinstance(spec, Mapping) or 'into' not in spec:
            raise InputError(f'{where}: frames.{frame} needs at least into: <frame_id>')
        unknown = set(spec) - {'into', 'rotation_xyzw', 'translation_m'}
        if unknown:
            raise InputError(
                f'{where}: frames.{frame}: unknown key(s) {", ".join(sorted(unknown))}'
            )
        rotation = _floats(spec.get('rotation_xyzw', (0, 0, 0, 1)), 4, f'{where}: frames.{frame}')
        translation = _floats(spec.get('translation_m', (0, 0, 0)), 3, f'{where}: frames.{frame}')
        if not np.isclose(np.linalg.norm(rotation), 1.0, atol=1e-6):
            raise InputError(f'{where}: frames.{frame}.rotation_xyzw must be a unit quaternion')
        out[str(frame)] = FrameMapping(
            str(spec['into']),
            (rotation[0], rotation[1], rotation[2], rotation[3]),
            (translation[0], translation[1], translation[2]),
        )
    return out


def _floats(raw: object, n: int, where: str) -> list[float]:
    if not isinstance(raw, Sequence) or isinstance(raw, str) or len(raw) != n:
        raise InputError(f'{where}: expected {n} numbers, got {raw!r}')
    try:
        values = [float(v) for v in raw]
    except (TypeError, ValueError) as exc:
        raise InputError(f'{where}: expected {n} numbers, got {raw!r}') from exc
    if not all(np.isfinite(values)):
        raise InputError(f'{where}: expected finite numbers, got {raw!r}')
    return values


def ordered_series(
    series: Mapping[str, TopicSeries],
) -> tuple[dict[str, TopicSeries], list[str], dict[str, dict[str, int]]]:
    """Every series of a bag read with its out-of-order stamps dropped (``monotonic_stamps``,
    in storage order: the order the recorder received them), the notes, and the counts per
    stream (for metrics.json ``inputs``)."""
    from arm_tracking.bagio import MarkerSeries

    out: dict[str, TopicSeries] = {}
    notes: list[str] = []
    counts: dict[str, dict[str, int]] = {}

    def check(name: str, s: Stamped) -> Stamped:
        c = monotonic_stamps(s.stamp_ns)
        if not c.dropped:
            return s
        notes.append(c.note(name))
        counts[name] = {'backwards': c.backwards, 'repeated': c.repeated}
        return s.take(c.keep)

    for topic, s in series.items():
        if isinstance(s, MarkerSeries):
            markers = {k: check(f'{topic} marker {k}', m) for k, m in s.markers.items()}
            out[topic] = MarkerSeries(
                s.frame_id, {k: m for k, m in markers.items() if isinstance(m, PoseSeries)}
            )
        else:
            out[topic] = check(topic, s)
    return out, notes, counts


def valid_reference_track(track: Track, max_speed_m_s: float) -> tuple[Track, str, dict[str, int]]:
    """``track`` without its invalid samples (``valid_reference``), the note and the counts."""
    c = valid_reference(track.t_s, track.position_m, max_speed_m_s)
    if not c.dropped:
        return track, '', {}
    kept = Track(track.t_s[c.keep], track.position_m[c.keep], track.name, track.dropped)
    return kept, c.note(track.name), {'at_origin': c.at_origin, 'jumps': c.jumps}
