"""Quaternion arithmetic on component arrays (x, y, z, w as four contiguous 1-D arrays).

The offline path handles millions of samples. An (N, 4) array read column by column is strided
(one value per 32 bytes), and the model's joint axes are signed coordinate axes, so a product
with a joint rotation needs 8 of the 16 multiplications. Working on contiguous components and
exploiting the sparse axes makes the kinematics several times faster than the generic
(..., 4) functions of :mod:`arm_tracking.geometry.quaternion`, which the tests compare against.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Quat = tuple[FloatArray, FloatArray, FloatArray, FloatArray]

_MIN_NORM = 1e-9


def from_array(q: npt.ArrayLike, name: str) -> tuple[Quat, tuple[int, ...]]:
    """Unit quaternion components of (..., 4) x, y, z, w and the leading shape.

    Samples with a zero or non-finite norm become NaN (one bad sample must not cost the others).
    """
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(
            f'{name}: expected quaternions of shape (N, 4) in x, y, z, w order, '
            f'got shape {arr.shape}'
        )
    lead = arr.shape[:-1]
    comps = np.ascontiguousarray(arr.reshape(-1, 4).T)  # free when the input came from to_array
    x, y, z, w = comps
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    inv = np.divide(1.0, norm, out=np.full_like(norm, np.nan), where=norm >= _MIN_NORM)
    return (x * inv, y * inv, z * inv, w * inv), lead


def to_array(q: Quat | FloatArray, lead: tuple[int, ...]) -> FloatArray:
    """(..., 4) x, y, z, w from components (a transposed view when ``lead`` is 1-D)."""
    stacked = np.asarray(q)
    out: FloatArray = stacked.reshape(4, -1).T.reshape(*lead, 4)
    return out


def vectors_to_array(v: FloatArray, lead: tuple[int, ...]) -> FloatArray:
    """(..., 3) from a (3, M) component array."""
    out: FloatArray = v.T.reshape(*lead, 3)
    return out


def mul(a: Quat, b: Quat) -> Quat:
    """a ⊗ b (Hamilton product)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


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
