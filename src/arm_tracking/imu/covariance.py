"""REP 145 covariance matrices from standard deviations.

A 3x3 row-major covariance per quantity: ``diag(stddev^2)``; all zeros means "unknown" and
element 0 = -1 means "not provided by this message" (e.g. orientation on ``imu/data_raw``).
"""

from __future__ import annotations

from collections.abc import Sequence

Covariance = tuple[float, float, float, float, float, float, float, float, float]

NOT_PROVIDED: Covariance = (-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
UNKNOWN: Covariance = (0.0,) * 9  # type: ignore[assignment]


def diagonal_covariance(stddev: float | Sequence[float] | None) -> Covariance:
    """``diag(s^2)`` for one stddev or three per-axis ones; None -> NOT_PROVIDED."""
    if stddev is None:
        return NOT_PROVIDED
    s = [float(stddev)] * 3 if isinstance(stddev, (int, float)) else [float(v) for v in stddev]
    if len(s) != 3 or any(v < 0 for v in s):
        raise ValueError(f'stddev must be one or three non-negative values, got {stddev!r}')
    return (s[0] ** 2, 0.0, 0.0, 0.0, s[1] ** 2, 0.0, 0.0, 0.0, s[2] ** 2)
