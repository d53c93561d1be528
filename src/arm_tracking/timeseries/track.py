"""A joint's position track: sample times and positions, sorted, finite, unique in time."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from arm_tracking.timeseries.resample import clean_series
from arm_tracking.vocabulary import JOINTS

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Track:
    """Positions (N, 3) in metres at times (N,) in seconds; ``name`` says where it came from."""

    t_s: FloatArray
    position_m: FloatArray
    name: str = ''
    dropped: int = 0  # samples removed as non-finite or duplicated in time

    @staticmethod
    def cleaned(t_s: FloatArray, position_m: FloatArray, name: str) -> Track:
        t, p, dropped = clean_series(
            np.asarray(t_s, dtype=np.float64), np.asarray(position_m, dtype=np.float64), name
        )
        return Track(t, p, name, dropped)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def start_s(self) -> float:
        return float(self.t_s[0])

    @property
    def end_s(self) -> float:
        return float(self.t_s[-1])

    def median_period_s(self) -> float:
        return self._median_period_s

    @cached_property
    def _median_period_s(self) -> float:  # once per track: a median of every interval
        return float(np.median(np.diff(self.t_s))) if len(self) > 1 else float('nan')


def ordered_joints(names: Iterable[str]) -> list[str]:
    """Joint names with shoulder, elbow, wrist first (in that order), then the rest sorted."""
    given = list(names)
    first = [j for j in JOINTS if j in given]
    return first + sorted(j for j in given if j not in JOINTS)
