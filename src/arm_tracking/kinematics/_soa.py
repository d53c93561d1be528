"""Quaternion arithmetic on component arrays (x, y, z, w as four contiguous 1-D arrays).

The offline path handles millions of samples. An (N, 4) array read column by column is strided
(one value per 32 bytes), and the model's joint axes are signed coordinate axes, so a product
with a joint rotation needs 8 of the 16 multiplications. Working on contiguous components and
exploiting the sparse axes makes the kinematics several times faster than the generic
(..., 4) functions of :mod:`arm_tracking.geometry.quaternion`, which the tests compare against.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Quat = tuple[FloatArray, FloatArray, FloatArray, FloatArray]

_MIN_NORM = 1e-9


def sandwich_matrix(left: npt.ArrayLike, right: npt.ArrayLike) -> FloatArray:
    """The 4 × 4 matrix M with M q = left ⊗ q ⊗ right for every q (x, y, z, w vectors).

    Both products are linear in q, so a constant rotation on each side costs one (4, 4) @ (4, N)
    matrix product instead of two quaternion products per sample.
    """
    from arm_tracking.geometry import quaternion as quat

    basis = np.eye(4)
    out: FloatArray = quat.multiply(quat.multiply(left, basis), right).T
    return out


#: Samples per chunk: the temporaries of one chunk stay in cache, which on this kind of machine
#: makes the vectorised kinematics about twice as fast as whole-array passes.
CHUNK = 16384


def flat_quaternions(q: npt.ArrayLike, name: str) -> tuple[FloatArray, tuple[int, ...]]:
    """``q`` as (M, 4) float64 rows and its leading shape; ValueError naming ``name`` otherwise."""
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(
            f'{name}: expected quaternions of shape (N, 4) in x, y, z, w order, '
            f'got shape {arr.shape}'
        )
    return arr.reshape(-1, 4), arr.shape[:-1]


def chunks(m: int) -> Iterator[slice]:
    """Consecutive slices of at most CHUNK samples covering range(m) (one empty slice if m = 0)."""
    if m == 0:
        yield slice(0, 0)
    for start in range(0, m, CHUNK):
        yield slice(start, min(start + CHUNK, m))


def components(rows: FloatArray, sandwich: FloatArray | None = None) -> Quat:
    """Unit quaternion components of (c, 4) rows; with ``sandwich`` (:func:`sandwich_matrix`)
    those of left ⊗ q ⊗ right. Rows with a zero or non-finite norm become NaN (one bad sample
    must not cost the others)."""
    comps = np.ascontiguousarray(rows.T) if sandwich is None else sandwich @ rows.T
    norm = np.sqrt(np.einsum('ij,ij->j', comps, comps))
    inv = np.divide(1.0, norm, out=np.full_like(norm, np.nan), where=norm >= _MIN_NORM)
    comps *= inv
    return (comps[0], comps[1], comps[2], comps[3])


def store(out: FloatArray, sl: slice, comps: Quat | FloatArray) -> None:
    """Write (k, c) components into rows ``sl`` of an (M, k) output."""
    out[sl] = np.asarray(comps).T


def conj_mul(a: Quat, b: Quat) -> Quat:
    """a⁻¹ ⊗ b for unit a: the rotation of frame b relative to frame a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx - ax * bw - ay * bz + az * by,
        aw * by + ax * bz - ay * bw - az * bx,
        aw * bz - ax * by + ay * bx - az * bw,
        aw * bw + ax * bx + ay * by + az * bz,
    )


def basis_axis(axis: npt.ArrayLike) -> tuple[int, float]:
    """(k, s) for an axis s·e_k; ValueError for any other axis."""
    a = np.asarray(axis, dtype=np.float64)
    k = int(np.argmax(np.abs(a)))
    if not (abs(abs(a[k]) - 1.0) < 1e-12 and np.count_nonzero(a) == 1):
        raise ValueError(f'expected a signed coordinate axis, got {a.tolist()}')
    return k, float(np.sign(a[k]))


def mul_axis(a: Quat, k: int, sin_half: FloatArray, cos_half: FloatArray) -> Quat:
    """a ⊗ (sin(θ/2) e_k, cos(θ/2)), i.e. R(a) R_k(θ): a rotation about the k-th axis of frame a.

    ``sin_half`` already carries the axis sign.
    """
    ax, ay, az, aw = a
    s, c = sin_half, cos_half
    if k == 0:
        return (aw * s + ax * c, ay * c + az * s, az * c - ay * s, aw * c - ax * s)
    if k == 1:
        return (ax * c - az * s, aw * s + ay * c, ax * s + az * c, aw * c - ay * s)
    return (ax * c + ay * s, ay * c - ax * s, aw * s + az * c, aw * c - az * s)


def axis_rotation(k: int, sin_half: FloatArray, cos_half: FloatArray) -> Quat:
    """(sin(θ/2) e_k, cos(θ/2)) as components."""
    zero = np.zeros_like(cos_half)
    comps = [zero, zero, zero]
    comps[k] = sin_half
    return (comps[0], comps[1], comps[2], cos_half)


def down_vector(q: Quat, length_m: float) -> FloatArray:
    """R(q) (0, 0, −L) as a (3, M) component array."""
    x, y, z, w = q
    out = np.empty((3, x.shape[0]))
    two_l = -2.0 * length_m
    out[0] = two_l * (x * z + y * w)
    out[1] = two_l * (y * z - x * w)
    out[2] = two_l * (0.5 - (x * x + y * y))
    return out
