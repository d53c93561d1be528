"""Robust spatial fits: outliers (a glitch, a swapped marker) are rejected, counted per joint.

Both methods start from an estimate outliers cannot drag (the median-type combination of many
small independent solutions), then iterate: residual norms |k0 R p + T - q| per sample, a
threshold per joint at its median plus ``outlier_mads`` robust standard deviations (1.4826 MAD:
the wrist's larger tracking errors are not the shoulder's outliers), a least-squares refit on
the samples within it, until the set of inliers stops changing. The weights shape only the
fit; the caller scores every valid sample.

- ``robust_umeyama``: start from the per-window Umeyama solutions (moments of each window,
  batched) combined by medians; refits from the moments, updated by the few samples whose
  status changed (no pass over all samples per iteration, beyond the residuals).
- ``robust_three_point``: the paper's per-frame transforms (eqs. 11-14); start from their
  median combination; an outlier sample removes its frame; the combination over the inlier
  frames is the mean scale, the chordal mean rotation (the projection of the summed rotation
  matrices onto SO(3)) and T = mean q-centroid - k0 R mean p-centroid, all from per-window sums.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_tracking.evaluation.errors import DegenerateGeometryError
from arm_tracking.evaluation.spatial import moments as mo
from arm_tracking.evaluation.spatial.similarity import Similarity
from arm_tracking.evaluation.spatial.three_point import pairwise_distance_sum, triad, triad_sine
from arm_tracking.vocabulary import JOINTS

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

DEFAULT_OUTLIER_MADS = 5.0  # Gaussian 3-D errors pass it with probability ~1 - 2e-5
MAD_TO_SIGMA = 1.4826
MIN_THRESHOLD_M = 1e-6  # noise-free data: rounding is not an outlier
MAX_ITERATIONS = 20
THRESHOLD_SAMPLES = 20_000  # per joint, for the median and MAD of the residual norms
SETTLED_SAMPLES, SETTLED_SHARE = 10, 1e-4  # inliers that may still flip once the fit is settled
FRAME_SUM_WIDTH = 17  # count, scale, R (9), p-centroid (3), q-centroid (3)


@dataclass(frozen=True)
class JointPairs:
    """One joint's matched samples: IMU side ``p`` (arm_base), reference ``q``, the time window
    of each, whether it is used for the fit (``fit``: the fit window), and the joint's weight."""

    joint: str
    p: FloatArray
    q: FloatArray
    window: IntArray
    fit: BoolArray
    weight: float = 1.0


@dataclass(frozen=True)
class RobustFit:
    similarity: Similarity
    inlier: dict[str, BoolArray]  # per joint, over its samples (False outside the fit window)
    rejected: dict[str, int]  # fit samples rejected as outliers
    iterations: int


def thresholds(residuals: Sequence[FloatArray], outlier_mads: float | None) -> list[float]:
    """Per group: median + outlier_mads * 1.4826 * MAD of the residual norms (inf: no limit)."""
    out = []
    for r in residuals:
        if outlier_mads is None or r.shape[0] == 0:
            out.append(float('inf'))
            continue
        median = float(np.median(r))
        mad = float(np.median(np.abs(r - median)))
        out.append(max(median + outlier_mads * MAD_TO_SIGMA * mad, MIN_THRESHOLD_M))
    return out


def pair_origin(pairs: Sequence[JointPairs]) -> tuple[FloatArray, FloatArray]:
    for j in pairs:
        if np.any(j.fit):
            k = int(np.argmax(j.fit))
            return j.p[k].copy(), j.q[k].copy()
    return np.zeros(3), np.zeros(3)


def window_moments(
    pairs: Sequence[JointPairs],
    n_windows: int,
    mask: Sequence[BoolArray],
    origin: tuple[FloatArray, FloatArray],
) -> mo.Moments:
    """(n_windows, joints, WIDTH) moments of each joint's samples selected by ``mask`` (unit
    weights; joint weights are applied by the caller)."""
    data = np.zeros((n_windows, len(pairs), mo.WIDTH))
    for k, (j, m) in enumerate(zip(pairs, mask, strict=True)):
        if np.any(m):
            every = bool(np.all(m))  # no copies of the samples for a mask of all of them
            part = mo.accumulate(
                j.window if every else j.window[m],
                n_windows,
                j.p if every else j.p[m],
                j.q if every else j.q[m],
                None,
                origin_p=origin[0],
                origin_q=origin[1],
            )
            data[:, k] = part.data
    return mo.Moments(data, origin[0], origin[1])


def _to_similarity(batch: mo.BatchSim3) -> Similarity:
    return Similarity(
        float(batch.scale), np.asarray(batch.rotation), np.asarray(batch.translation)
    )


def project_to_rotation(m: FloatArray) -> FloatArray:
    """The rotation(s) nearest (..., 3, 3) matrices in the Frobenius norm (SVD, det +1): of a
    sum of rotation matrices, their chordal mean."""
    U, _, Vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(U @ Vt))
    S = np.ones((*m.shape[:-2], 3))
    S[..., 2] = np.where(d == 0, 1.0, d)
    return np.asarray((U * S[..., None, :]) @ Vt)


def rotation_angles(rotations: FloatArray, reference: FloatArray) -> FloatArray:
    """Angles (rad) of (..., 3, 3) rotations relative to one reference rotation (3, 3)."""
    cosine = (np.einsum('...ij,ij->...', rotations, reference) - 1.0) / 2.0
    return np.asarray(np.arccos(np.clip(cosine, -1.0, 1.0)))


def _robust_rotation_mean(rotations: FloatArray) -> FloatArray:
    """Chordal mean of (N, 3, 3) rotations after dropping those more than 3 robust standard
    deviations (in angle) from a first mean."""
    mean = project_to_rotation(rotations.sum(axis=0))
    angles = rotation_angles(rotations, mean)
    median = float(np.median(angles))
    mad = float(np.median(np.abs(angles - median)))
    keep = angles <= median + 3.0 * MAD_TO_SIGMA * max(mad, 1e-9)
    return project_to_rotation(rotations[keep].sum(axis=0))


def _start_from_windows(m: mo.Moments, weights: FloatArray, with_scale: bool) -> Similarity | None:
    """Medians of the per-window solutions (windows that spread at least half as much as the
    median window across their second axis); None with fewer than three such windows."""
    pooled = m.with_data(np.einsum('kjc,j->kc', m.data, weights))
    usable = pooled.weight > 0
    if np.count_nonzero(usable) < 3:
        return None
    each = pooled.with_data(pooled.data[usable])
    second = mo.spread(each)[:, 1]
    good = second >= max(0.5 * float(np.median(second)), 1e-3)
    if np.count_nonzero(good) < 3:
        return None
    sims = mo.umeyama(each.with_data(each.data[good]), with_scale)
    ok = np.isfinite(sims.scale)
    if np.count_nonzero(ok) < 3:
        return None
    scale = float(np.median(sims.scale[ok]))
    rotation = _robust_rotation_mean(sims.rotation[ok])
    # the translation each window implies with the common scale and rotation
    w, sp, sq = each.data[good][ok, 0], each.data[good][ok, 1:4], each.data[good][ok, 4:7]
    local = sq / w[:, None] - scale * (sp / w[:, None]) @ rotation.T
    t_local = np.median(local, axis=0)
    t = t_local + m.origin_q - scale * rotation @ m.origin_p
    return Similarity(scale, rotation, t)


def _squared_residuals(j: JointPairs, sim: Similarity) -> FloatArray:
    """|k0 R p + T - q|^2 per sample, in place on one (N, 3) temporary."""
    r = j.p @ (sim.scale * sim.rotation).T
    r += sim.translation
    r -= j.q
    return np.asarray(np.einsum('ij,ij->i', r, r))


def squared_limits(
    squared: Sequence[FloatArray], masks: Sequence[BoolArray], outlier_mads: float
) -> list[float]:
    """``thresholds`` (squared) of each joint's residual norms over its masked samples, from an
    even subsample of at most THRESHOLD_SAMPLES (medians of hundreds of thousands of samples
    cost more than the fit; quantiles of 20000 are within a fraction of a percent)."""
    picked = []
    for r2, m in zip(squared, masks, strict=True):
        values = r2[m]
        step = max(1, values.shape[0] // THRESHOLD_SAMPLES)
        picked.append(np.sqrt(values[::step]))
    return [t * t for t in thresholds(picked, outlier_mads)]


def robust_umeyama(
    pairs: Sequence[JointPairs],
    n_windows: int,
    with_scale: bool = True,
    outlier_mads: float | None = DEFAULT_OUTLIER_MADS,
    fit_moments: mo.Moments | None = None,
) -> tuple[RobustFit, mo.Moments]:
    """Trimmed Umeyama over all joints; returns the fit and the final fit moments
    (n_windows, joints, WIDTH), joint weights and inlier masks applied (for the bootstrap and
    the observability check). ``outlier_mads`` None: plain least squares. ``fit_moments``: the
    unit-weight moments of the fit samples when the caller has them already (``window_moments``
    with ``pair_origin``)."""
    # the caller's moments' origin when given: the updates below must be about the same one
    origin = (
        pair_origin(pairs) if fit_moments is None else (fit_moments.origin_p, fit_moments.origin_q)
    )
    weights = np.array([j.weight for j in pairs], dtype=np.float64)
    fit_masks = [np.asarray(j.fit, dtype=bool) for j in pairs]
    base = (
        window_moments(pairs, n_windows, fit_masks, origin) if fit_moments is None else fit_moments
    )
    total_w = float(np.einsum('kj,j->', base.weight, weights))
    if total_w <= 0 or sum(int(np.count_nonzero(m)) for m in fit_masks) < 3:
        raise DegenerateGeometryError(
            'least-squares alignment needs at least 3 weighted points in the fit'
        )

    def solve(current: mo.Moments) -> Similarity:
        pooled = current.with_data(np.einsum('kjc,j->c', current.data, weights))
        return _to_similarity(mo.umeyama(pooled, with_scale))

    inlier = [m.copy() for m in fit_masks]
    total_n = sum(int(np.count_nonzero(m)) for m in fit_masks)
    if outlier_mads is None:
        fit = RobustFit(
            solve(base),
            dict(zip((j.joint for j in pairs), inlier, strict=True)),
            dict.fromkeys((j.joint for j in pairs), 0),
            1,
        )
        return fit, base.with_data(base.data * weights[None, :, None])
    start = _start_from_windows(base, weights, with_scale)
    sim = start if start is not None else solve(base)
    current = base
    iterations = 0
    for iterations in range(1, MAX_ITERATIONS + 1):
        squared = [_squared_residuals(j, sim) for j in pairs]
        limits = squared_limits(squared, fit_masks, outlier_mads)
        new = [m & (r <= lim) for r, m, lim in zip(squared, fit_masks, limits, strict=True)]
        changed = [a != b for a, b in zip(new, inlier, strict=True)]
        n_changed = sum(int(np.count_nonzero(c)) for c in changed)
        if iterations > 1 and n_changed <= max(SETTLED_SAMPLES, SETTLED_SHARE * total_n):
            break  # a handful of samples at the threshold no longer move the fit
        # moments updated by the samples that changed status only
        gained = window_moments(
            pairs, n_windows, [c & n for c, n in zip(changed, new, strict=True)], origin
        )
        lost = window_moments(
            pairs, n_windows, [c & ~n for c, n in zip(changed, new, strict=True)], origin
        )
        current = current.with_data(current.data + gained.data - lost.data)
        inlier = new
        sim = solve(current)
    names = [j.joint for j in pairs]
    rejected = {
        n: int(np.count_nonzero(f & ~i)) for n, f, i in zip(names, fit_masks, inlier, strict=True)
    }
    fit = RobustFit(sim, dict(zip(names, inlier, strict=True)), rejected, iterations)
    return fit, current.with_data(current.data * weights[None, :, None])


# --- the paper's three-point method, frame by frame -------------------------------------------


@dataclass(frozen=True)
class Frames:
    """Frames where shoulder, elbow and wrist were all matched: (N, 3, 3) frame, joint, xyz."""

    p: FloatArray
    q: FloatArray
    window: IntArray
    index: dict[str, IntArray]  # per joint: the sample index of each frame in its JointPairs
    t_s: FloatArray


def per_frame_three_point(
    frames: Frames, min_triad_sine: float
) -> tuple[BoolArray, FloatArray, FloatArray]:
    """Which frames have a triad on both sides, and their eq. (11) scales and eq. (12) rotations
    (for the usable frames only)."""
    p, q = frames.p, frames.q
    usable = (triad_sine(p[:, 0], p[:, 1], p[:, 2]) >= min_triad_sine) & (
        triad_sine(q[:, 0], q[:, 1], q[:, 2]) >= min_triad_sine
    )
    pu, qu = p[usable], q[usable]
    scale = pairwise_distance_sum(qu[:, 0], qu[:, 1], qu[:, 2]) / pairwise_distance_sum(
        pu[:, 0], pu[:, 1], pu[:, 2]
    )
    rotation = triad(qu[:, 0], qu[:, 1], qu[:, 2]) @ np.swapaxes(
        triad(pu[:, 0], pu[:, 1], pu[:, 2]), 1, 2
    )
    return usable, np.asarray(scale), np.asarray(rotation)


def frame_sums(
    window: IntArray,
    n_windows: int,
    *,
    scale: FloatArray,
    rotation: FloatArray,
    p_centroid: FloatArray,
    q_centroid: FloatArray,
) -> FloatArray:
    """(n_windows, FRAME_SUM_WIDTH) per-window sums of the per-frame three-point solutions."""
    values = np.column_stack(
        [np.ones(scale.shape[0]), scale, rotation.reshape(-1, 9), p_centroid, q_centroid]
    )
    out = np.zeros((n_windows, FRAME_SUM_WIDTH))
    for c in range(FRAME_SUM_WIDTH):
        out[:, c] = np.bincount(window, weights=values[:, c], minlength=n_windows)[:n_windows]
    return out


def combine_frame_sums(sums: FloatArray) -> mo.BatchSim3:
    """Mean scale, chordal mean rotation, T = mean q-centroid - k0 R mean p-centroid, over the
    leading axes of (..., FRAME_SUM_WIDTH) sums (NaN where no frame)."""
    n = sums[..., 0]
    safe = np.where(n > 0, n, 1.0)
    scale = np.where(n > 0, sums[..., 1] / safe, np.nan)
    R = project_to_rotation(sums[..., 2:11].reshape(*sums.shape[:-1], 3, 3))
    cp, cq = sums[..., 11:14] / safe[..., None], sums[..., 14:17] / safe[..., None]
    T = cq - scale[..., None] * np.einsum('...ij,...j->...i', R, cp)
    return mo.BatchSim3(np.asarray(scale), R, np.asarray(T))


@dataclass(frozen=True)
class RobustThreePointFit:
    fit: RobustFit
    frame_sums: FloatArray  # (n_windows, FRAME_SUM_WIDTH) over the inlier frames
    frames_used: int
    frames_collinear: int
    rotation_spread_deg: float  # median angle of the per-frame rotations from the combined one


def robust_three_point(
    pairs: Sequence[JointPairs],
    frames: Frames,
    n_windows: int,
    min_triad_sine: float,
    outlier_mads: float | None = DEFAULT_OUTLIER_MADS,
) -> RobustThreePointFit:
    """The three-point transform combined over the inlier frames (see the module docstring)."""
    usable, scale, rotation = per_frame_three_point(frames, min_triad_sine)
    n_usable = int(np.count_nonzero(usable))
    if n_usable < 1:
        raise DegenerateGeometryError(
            f'three-point alignment: all {frames.p.shape[0]} frames have shoulder, elbow and '
            f'wrist collinear (sin < {min_triad_sine:g}); the triad rotation is undefined. Use '
            'umeyama, or record motion with the elbow bent.'
        )
    cp, cq = frames.p[usable].mean(axis=1), frames.q[usable].mean(axis=1)
    window = frames.window[usable]
    # robust start: median scale, trimmed chordal mean, median translation (the former method)
    k0 = float(np.median(scale))
    R = _robust_rotation_mean(rotation)
    sim = Similarity(k0, R, np.median(cq - k0 * cp @ R.T, axis=0))

    def _sums(ok: BoolArray) -> FloatArray:
        return frame_sums(
            window[ok],
            n_windows,
            scale=scale[ok],
            rotation=rotation[ok],
            p_centroid=cp[ok],
            q_centroid=cq[ok],
        )

    by_joint = {j.joint: j for j in pairs}
    fit_masks = {j.joint: np.asarray(j.fit, dtype=bool) for j in pairs}
    frame_ok = np.ones(n_usable, dtype=bool)
    inlier = dict(fit_masks)
    iterations = 0
    for iterations in range(1, MAX_ITERATIONS + 1):
        squared = {n: _squared_residuals(j, sim) for n, j in by_joint.items()}
        names = list(squared)
        limits = dict(
            zip(
                names,
                squared_limits(
                    [squared[n] for n in names], [fit_masks[n] for n in names], outlier_mads
                )
                if outlier_mads is not None
                else [float('inf')] * len(names),
                strict=True,
            )
        )
        inlier = {n: fit_masks[n] & (squared[n] <= limits[n]) for n in names}
        new_ok = np.ones(n_usable, dtype=bool)
        for n, index in frames.index.items():
            new_ok &= inlier[n][index[usable]]
        if not np.any(new_ok):
            break
        if iterations > 1 and np.array_equal(new_ok, frame_ok):
            break
        frame_ok = new_ok
        sums = _sums(frame_ok)
        combined = combine_frame_sums(sums.sum(axis=0))
        sim = _to_similarity(combined)
    sums = _sums(frame_ok)
    rejected = {n: int(np.count_nonzero(fit_masks[n] & ~inlier[n])) for n in inlier}
    spread = float(np.degrees(np.median(rotation_angles(rotation, sim.rotation))))
    return RobustThreePointFit(
        RobustFit(sim, inlier, rejected, iterations),
        sums,
        int(np.count_nonzero(frame_ok)),
        int(frames.p.shape[0] - n_usable),
        spread,
    )


def matched_frames(pairs: Mapping[str, JointPairs], t_s: Mapping[str, FloatArray]) -> Frames:
    """The instants at which every one of shoulder, elbow and wrist has a fit sample."""
    names = JOINTS
    missing = [n for n in names if n not in pairs]
    if missing:
        raise DegenerateGeometryError(
            f'three-point alignment needs shoulder, elbow and wrist; have {", ".join(pairs)}'
        )
    common = t_s[names[0]][pairs[names[0]].fit]
    for n in names[1:]:
        common = np.intersect1d(common, t_s[n][pairs[n].fit])
    index = {n: np.searchsorted(t_s[n], common).astype(np.intp) for n in names}
    p = np.stack([pairs[n].p[index[n]] for n in names], axis=1)
    q = np.stack([pairs[n].q[index[n]] for n in names], axis=1)
    return Frames(p, q, pairs[names[0]].window[index[names[0]]], index, common)
