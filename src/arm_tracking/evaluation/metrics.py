"""Per-joint error statistics in the docs/architecture.md §5 ``metrics.json`` schema."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from arm_tracking.geometry.vectors import row_norms

FloatArray = NDArray[np.float64]
AXES = ('x', 'y', 'z')
SCHEMA = 'arm_tracking.metrics/1'


def joint_metrics(errors_m: FloatArray) -> dict[str, Any]:
    """Statistics of (N, 3) errors (estimate - OptiTrack, metres): rmse, mean, std, max_abs, ...

    ``std`` is the population standard deviation (ddof 0), so rmse^2 = mean^2 + std^2 per axis.
    """
    e = np.asarray(errors_m, dtype=np.float64).reshape(-1, 3)
    n = int(e.shape[0])
    if n == 0:
        nan = float('nan')
        return {
            'n': 0,
            'rmse': dict.fromkeys((*AXES, 'norm'), nan),
            'mean': dict.fromkeys(AXES, nan),
            'std': dict.fromkeys(AXES, nan),
            'max_abs': dict.fromkeys((*AXES, 'norm'), nan),
            'median_norm': nan,
            'p95_norm': nan,
        }
    norm = row_norms(e)
    axes = np.ascontiguousarray(e.T)  # (3, N): each axis's reductions over contiguous memory
    rmse = np.sqrt(np.mean(axes * axes, axis=1))
    mean = np.mean(axes, axis=1)
    std = np.std(axes, axis=1)
    max_abs = np.max(np.abs(axes), axis=1)
    median, p95 = np.quantile(norm, [0.5, 0.95])  # one partition for both
    return {
        'n': n,
        'rmse': {**_axes(rmse), 'norm': float(np.sqrt(np.mean(norm * norm)))},
        'mean': _axes(mean),
        'std': _axes(std),
        'max_abs': {**_axes(max_abs), 'norm': float(np.max(norm))},
        'median_norm': float(median),
        'p95_norm': float(p95),
    }


def _axes(values: FloatArray) -> dict[str, float]:
    return {a: float(v) for a, v in zip(AXES, values, strict=True)}


def json_safe(value: Any) -> Any:
    """Numbers JSON can hold: NaN and infinities become None, numpy scalars floats,
    recursively through dicts, lists and tuples (metrics.json is strict JSON)."""
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    v = float(value)
    return v if np.isfinite(v) else None
