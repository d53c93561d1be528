"""Time alignment of the per-segment sample streams for the live node.

A sample set is emitted only when every segment has a sample within ``tolerance_ns`` of each
other (max stamp − min stamp ≤ tolerance); samples are never combined across a larger gap. Each
sample is used at most once. A sample that can no longer be part of a set (older than one that
was used, or pushed out of a full buffer) is counted as skipped for its segment.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple


class Sample(NamedTuple):
    """One IMU sample: measurement time (ns), orientation x, y, z, w, angular rate (rad/s).

    A NamedTuple: the node creates hundreds per second and a tuple is the cheapest record.
    """

    stamp_ns: int
    orientation_xyzw: Sequence[float]
    angular_rate_rad_s: Sequence[float] = (0.0, 0.0, 0.0)


class SampleSet(NamedTuple):
    """Time-aligned samples of every segment; ``stamp_ns`` is the newest sample's stamp."""

    stamp_ns: int
    samples: dict[str, Sample]

    @property
    def spread_ns(self) -> int:
        stamps = [s.stamp_ns for s in self.samples.values()]
        return max(stamps) - min(stamps)


@dataclass
class SyncCounters:
    """What the synchroniser did, per segment where it matters."""

    sets: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    out_of_order: dict[str, int] = field(default_factory=dict)

    @property
    def skipped_total(self) -> int:
        return sum(self.skipped.values())


class SampleSynchronizer:
    """Pairs the latest samples of several streams whose stamps agree within a tolerance."""

    def __init__(self, segments: Iterable[str], tolerance_ns: int, buffer_size: int = 32) -> None:
        self.segments = tuple(segments)
        if not self.segments:
            raise ValueError('SampleSynchronizer needs at least one segment')
        if tolerance_ns < 0:
            raise ValueError(f'sync tolerance must be >= 0 ns, got {tolerance_ns}')
        self.tolerance_ns = int(tolerance_ns)
        self._buffers: dict[str, deque[Sample]] = {s: deque() for s in self.segments}
        self._buffer_size = buffer_size
        # Newest stamp accepted per segment, kept after its sample left the buffer: a repeat of
        # an already used stamp is out of order too.
        self._newest_ns: dict[str, int] = {}
        self.counters = SyncCounters(
            skipped=dict.fromkeys(self.segments, 0), out_of_order=dict.fromkeys(self.segments, 0)
        )

    def add(self, segment: str, sample: Sample) -> SampleSet | None:
        """Buffer ``sample``; return the sample set it completes, if any."""
        buf = self._buffers.get(segment)
        if buf is None:
            raise KeyError(f'unknown segment {segment!r}, expected one of {self.segments}')
        newest = self._newest_ns.get(segment)
        if newest is not None and sample.stamp_ns <= newest:
            self.counters.out_of_order[segment] += 1
            return None
        self._newest_ns[segment] = sample.stamp_ns
        buf.append(sample)
        if len(buf) > self._buffer_size:
            buf.popleft()
            self.counters.skipped[segment] += 1
        return self._match(segment, sample)

    def _match(self, segment: str, sample: Sample) -> SampleSet | None:
        t = sample.stamp_ns
        tol = self.tolerance_ns
        lo = hi = t
        chosen: dict[str, Sample] = {segment: sample}
        for other, buf in self._buffers.items():
            if other == segment:
                continue
            best = None
            best_gap = tol + 1
            for s in buf:  # a handful of samples: the stream rates are similar
                gap = s.stamp_ns - t
                if gap < 0:
                    gap = -gap
                if gap < best_gap:
                    best, best_gap = s, gap
            if best is None:
                return None
            chosen[other] = best
            lo = min(lo, best.stamp_ns)
            hi = max(hi, best.stamp_ns)
        if hi - lo > tol:
            return None
        skipped = self.counters.skipped
        for name, used in chosen.items():
            buf = self._buffers[name]
            while buf and buf[0].stamp_ns <= used.stamp_ns:
                if buf.popleft() is not used:
                    skipped[name] += 1
        self.counters.sets += 1
        return SampleSet(hi, chosen)

    def reset(self) -> None:
        """Forget buffered samples and stamps (counters are kept)."""
        for buf in self._buffers.values():
            buf.clear()
        self._newest_ns.clear()
