"""Checking and normalising segment orientation inputs shared by the kinematics functions."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_MIN_NORM = 1e-9


def normalized_or_nan(q: npt.ArrayLike, name: str) -> FloatArray:
    """Unit quaternions (..., 4); samples with a zero or non-finite norm become NaN.

    Offline sessions hold millions of samples: one bad sample must not cost the good ones, so
    it yields NaN outputs for that sample only (the node rejects such messages on arrival).
    """
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(
            f'{name}: expected quaternions of shape (N, 4) in x, y, z, w order, '
            f'got shape {arr.shape}'
        )
    norm = np.sqrt(np.einsum('...i,...i->...', arr, arr))
    norm = np.where(norm >= _MIN_NORM, norm, np.nan)
    out: FloatArray = arr / norm[..., None]
    return out
