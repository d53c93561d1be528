"""Weighted sufficient statistics ("moments") of point pairs per time window, and the closed
forms computed from them, batched over any leading axes.

For pairs (p_i, q_i) (p on the IMU side in arm_base, q the OptiTrack reference) with weights
w_i, the sums ::

    W = sum w,  P = sum w p,  Q = sum w q,  QP = sum w q p^T,  PP = sum w p p^T,  QQ = sum w q q^T

determine Umeyama's least-squares similarity (Umeyama 1991, eqs. 34-43) and, for any transform
(k0, R, T), the second moment of the errors e = k0 R p + T - q (``error_moments``). Moments
add: those of a union of windows are the sums of the windows' moments, so a resample that
draws windows with repetition (a block bootstrap) is a matrix product ``counts @ moments``
and a batched 3x3 SVD, never a pass over the samples.

Layout: the last axis of a moment array has ``WIDTH`` = 34 entries, W, P (3), Q (3), QP (9), PP
(9), QQ (9), matrices row-major. Points are accumulated relative to an ``origin`` pair (e.g. the
first sample's), which keeps the sums well conditioned for OptiTrack coordinates metres from the
room origin; ``Moments`` carries it and ``sim3`` puts it back into the translation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

WIDTH = 34
_W, _P, _Q, _QP, _PP, _QQ = 0, slice(1, 4), slice(4, 7), slice(7, 16), slice(16, 25), slice(25, 34)


@dataclass(frozen=True)
class Moments:
    """Moment arrays ``data`` (..., WIDTH) of pairs taken relative to ``origin_p``/``origin_q``."""

    data: FloatArray
    origin_p: FloatArray
    origin_q: FloatArray

    def with_data(self, data: FloatArray) -> Moments:
        return Moments(np.asarray(data, dtype=np.float64), self.origin_p, self.origin_q)

    @property
    def weight(self) -> FloatArray:
        return np.asarray(self.data[..., _W])


def accumulate(
    bins: IntArray,
    n_bins: int,
    p: FloatArray,
    q: FloatArray,
    w: FloatArray | None,
    *,
    origin_p: FloatArray,
    origin_q: FloatArray,
) -> Moments:
    """Moments (n_bins, WIDTH) of the pairs (p_i, q_i) with weight w_i summed into ``bins``
    (``w`` None: unit weights, the products by 1 skipped).

    One ``bincount`` per entry (34 passes over N-vectors): no (N, 34) temporary, so hours of
    samples cost a few hundred MB less than stacking them would. The coordinates are taken
    as contiguous rows (3, N) once: every product and bincount then reads contiguous memory.
    """
    pc = np.ascontiguousarray((np.asarray(p, dtype=np.float64) - origin_p).T)
    qc = np.ascontiguousarray((np.asarray(q, dtype=np.float64) - origin_q).T)
    weights = None if w is None else np.asarray(w, dtype=np.float64)
    out = np.zeros((n_bins, WIDTH))

    def add(column: int, values: FloatArray | None) -> None:
        out[:, column] = np.bincount(bins, weights=values, minlength=n_bins)[:n_bins]

    add(0, weights)
    wp = [pc[a] if weights is None else weights * pc[a] for a in range(3)]
    wq = [qc[a] if weights is None else weights * qc[a] for a in range(3)]
    for a in range(3):
        add(1 + a, wp[a])
        add(4 + a, wq[a])
    for a in range(3):
        for b in range(3):
            add(7 + 3 * a + b, wq[a] * pc[b])
            if b >= a:  # symmetric: fill both triangles from one sum
                add(16 + 3 * a + b, wp[a] * pc[b])
                add(25 + 3 * a + b, wq[a] * qc[b])
    for block in (16, 25):
        for a in range(3):
            for b in range(a):
                out[:, block + 3 * a + b] = out[:, block + 3 * b + a]
    return Moments(out, np.asarray(origin_p, float), np.asarray(origin_q, float))


@dataclass(frozen=True)
class BatchSim3:
    """Similarity transforms over leading batch axes: p' = scale R p + translation."""

    scale: FloatArray  # (...)
    rotation: FloatArray  # (..., 3, 3)
    translation: FloatArray  # (..., 3)

    def apply(self, points: FloatArray) -> FloatArray:
        """(N, 3) points through a single (unbatched) transform."""
        return np.asarray(self.scale * points @ self.rotation.T + self.translation)


def _parts(data: FloatArray) -> tuple[FloatArray, ...]:
    lead = data.shape[:-1]
    w = data[..., _W]
    return (
        w,
        data[..., _P],
        data[..., _Q],
        data[..., _QP].reshape(*lead, 3, 3),
        data[..., _PP].reshape(*lead, 3, 3),
        data[..., _QQ].reshape(*lead, 3, 3),
    )


def _safe(w: FloatArray) -> FloatArray:
    return np.where(w > 0, w, 1.0)


def centred_covariance_p(m: Moments) -> FloatArray:
    """(..., 3, 3) weighted covariance of the IMU-side points (eq. 36's sigma_p^2 is its trace)."""
    w, sp, _, _, spp, _ = _parts(m.data)
    ws = _safe(w)[..., None]
    mu = sp / ws
    return np.asarray(spp / ws[..., None] - mu[..., :, None] * mu[..., None, :])


def spread(m: Moments) -> FloatArray:
    """(..., 3) RMS extent of the IMU-side points along their principal axes, largest first:
    the singular values of the centred, weight-normalised point cloud (metres)."""
    eig = np.linalg.eigvalsh(centred_covariance_p(m))[..., ::-1]
    return np.asarray(np.sqrt(np.clip(eig, 0.0, None)))


def umeyama(m: Moments, with_scale: bool = True) -> BatchSim3:
    """Umeyama's closed form (eqs. 38-42) from moments, over the leading axes.

    Sigma = QP / W - mu_q mu_p^T = U D V^T, R = U S V^T with S = diag(1, 1, det(U) det(V)),
    k0 = tr(D S) / sigma_p^2, T = mu_q - k0 R mu_p. Batches with no weight or no spread give NaN
    (the caller checks observability first, ``spread``).
    """
    w, sp, sq, sqp, _, _ = _parts(m.data)
    ws = _safe(w)
    mu_p, mu_q = sp / ws[..., None], sq / ws[..., None]
    sigma = sqp / ws[..., None, None] - mu_q[..., :, None] * mu_p[..., None, :]
    var_p = np.trace(centred_covariance_p(m), axis1=-2, axis2=-1)
    U, D, Vt = np.linalg.svd(sigma)
    d = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    d = np.where(d == 0, 1.0, d)
    S = np.ones(D.shape)
    S[..., 2] = d
    R = (U * S[..., None, :]) @ Vt
    if with_scale:
        with np.errstate(invalid='ignore', divide='ignore'):
            k0 = np.sum(D * S, axis=-1) / var_p
    else:
        k0 = np.ones(w.shape)
    bad = ~((w > 0) & (var_p > 0))
    k0 = np.where(bad, np.nan, k0)
    T = mu_q - k0[..., None] * np.einsum('...ij,...j->...i', R, mu_p)
    return _with_origin(BatchSim3(np.asarray(k0), R, T), m)


def _with_origin(local: BatchSim3, m: Moments) -> BatchSim3:
    """From q - o_q = k0 R (p - o_p) + T_local to q = k0 R p + T."""
    t = (
        local.translation
        + m.origin_q
        - local.scale[..., None] * np.einsum('...ij,j->...i', local.rotation, m.origin_p)
    )
    return BatchSim3(local.scale, local.rotation, np.asarray(t))


def error_moments(m: Moments, sim: BatchSim3) -> FloatArray:
    """(..., 3, 3) sum of w e e^T for e = k0 R p + T - q, exact from the moments.

    With a = k0 R p + T': sum w a a^T = k0^2 R PP R^T + k0 (R P T'^T + T' P^T R^T) + W T' T'^T,
    sum w a q^T = k0 R QP^T + T' Q^T; then sum w e e^T = aa - aq - aq^T + QQ. ``sim`` broadcasts
    against the moments' leading axes; T' is the translation in the origin-relative coordinates.
    """
    w, sp, sq, sqp, spp, sqq = _parts(m.data)
    k = np.asarray(sim.scale)[..., None, None]
    R = sim.rotation
    t = (
        sim.translation
        - m.origin_q
        + np.asarray(sim.scale)[..., None] * np.einsum('...ij,j->...i', R, m.origin_p)
    )
    Rp = np.einsum('...ij,...j->...i', R, sp)
    aa = (
        k * k * (R @ spp @ np.swapaxes(R, -1, -2))
        + k * (Rp[..., :, None] * t[..., None, :] + t[..., :, None] * Rp[..., None, :])
        + w[..., None, None] * (t[..., :, None] * t[..., None, :])
    )
    aq = k * (R @ np.swapaxes(sqp, -1, -2)) + t[..., :, None] * sq[..., None, :]
    return np.asarray(aa - aq - np.swapaxes(aq, -1, -2) + sqq)


def residual_rms(m: Moments, sim: BatchSim3) -> FloatArray:
    """(...) per-axis RMS of the errors: sqrt(trace(sum w e e^T) / (3 W))."""
    e = error_moments(m, sim)
    w = m.weight
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.asarray(np.sqrt(np.clip(np.trace(e, axis1=-2, axis2=-1), 0.0, None) / (3.0 * w)))
