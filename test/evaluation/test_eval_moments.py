"""Moments of point pairs: Umeyama, residual second moments and spreads from sums, batched."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parent))

from eval_synthetic import TRUE_SIMILARITY

from arm_tracking.evaluation.spatial import moments as mo
from arm_tracking.evaluation.spatial import umeyama


def _pairs(seed: int = 0, n: int = 900, offset: float = 0.0):
    rng = np.random.default_rng(seed)
    p = rng.normal(scale=0.3, size=(n, 3))
    q = TRUE_SIMILARITY.apply(p) + offset + rng.normal(scale=0.01, size=(n, 3))
    w = rng.uniform(0.2, 2.0, n)
    bins = rng.integers(0, 30, n)
    return p, q, w, bins


def test_unit_weights_may_be_left_out():
    p, q, _, bins = _pairs(3)
    ones = mo.accumulate(bins, 30, p, q, np.ones(p.shape[0]), origin_p=p[0], origin_q=q[0])
    unit = mo.accumulate(bins, 30, p, q, None, origin_p=p[0], origin_q=q[0])
    np.testing.assert_array_equal(unit.data, ones.data)
    assert unit.data[:, 0].sum() == p.shape[0]


def test_moments_of_windows_add_up_to_the_direct_umeyama():
    p, q, w, bins = _pairs()
    m = mo.accumulate(bins, 30, p, q, w, origin_p=p[0], origin_q=q[0])
    total = m.with_data(m.data.sum(axis=0))
    direct = umeyama(p, q, w)
    fitted = mo.umeyama(total)
    assert float(fitted.scale) == pytest.approx(direct.scale, rel=1e-12)
    np.testing.assert_allclose(fitted.rotation, direct.rotation, atol=1e-12)
    np.testing.assert_allclose(fitted.translation, direct.translation, atol=1e-11)
    se3 = mo.umeyama(total, with_scale=False)
    assert float(se3.scale) == 1.0
    np.testing.assert_allclose(
        se3.rotation, umeyama(p, q, w, with_scale=False).rotation, atol=1e-12
    )


def test_error_moments_equal_the_sum_over_samples_for_any_transform():
    p, q, w, bins = _pairs(1)
    m = mo.accumulate(bins, 30, p, q, w, origin_p=p[5], origin_q=q[7])
    other = mo.BatchSim3(
        np.asarray(0.9), Rotation.from_rotvec([0.1, -0.2, 0.3]).as_matrix(), np.array([1.0, 0, 2])
    )
    e = other.apply(p) - q
    direct = np.einsum('i,ij,ik->jk', w, e, e)
    total = m.with_data(m.data.sum(axis=0))
    np.testing.assert_allclose(mo.error_moments(total, other), direct, rtol=1e-10)
    # per window too (batched over the windows)
    per_window = mo.error_moments(m, other)
    for k in (0, 11, 29):
        rows = bins == k
        expected = np.einsum('i,ij,ik->jk', w[rows], e[rows], e[rows])
        np.testing.assert_allclose(per_window[k], expected, rtol=1e-9, atol=1e-15)
    rms = float(mo.residual_rms(total, other))
    assert rms == pytest.approx(np.sqrt(np.sum(w * np.sum(e**2, 1)) / (3 * w.sum())), rel=1e-10)


def test_far_from_the_origin_the_sums_stay_exact():
    # OptiTrack coordinates kilometres away (a scene far from the room origin) lose nothing
    # when the sums are taken relative to a sample.
    p, q, w, bins = _pairs(2, offset=5000.0)
    m = mo.accumulate(bins, 30, p, q, w, origin_p=p[0], origin_q=q[0])
    fitted = mo.umeyama(m.with_data(m.data.sum(axis=0)))
    direct = umeyama(p, q, w)
    np.testing.assert_allclose(fitted.translation, direct.translation, atol=1e-8)
    assert float(fitted.scale) == pytest.approx(direct.scale, rel=1e-10)


def test_spread_is_the_principal_rms_extent_and_a_line_has_none_across():
    rng = np.random.default_rng(3)
    t = rng.uniform(-1.0, 1.0, 500)
    line = np.outer(t, [0.0, 0.0, -0.5])
    m = mo.accumulate(
        np.zeros(500, np.intp),
        1,
        line,
        line,
        np.ones(500),
        origin_p=np.zeros(3),
        origin_q=np.zeros(3),
    )
    s = mo.spread(m)[0]
    assert s[0] == pytest.approx(0.5 * np.std(t), rel=1e-9)
    assert s[1] < 1e-9 and s[2] < 1e-9
    # no weight or no spread: NaN, never a number that looks like an answer
    assert not np.isfinite(mo.umeyama(m.with_data(np.zeros((2, mo.WIDTH)))).scale).any()


def test_batched_fits_of_resampled_windows_match_refits_of_the_drawn_samples():
    p, q, w, bins = _pairs(4)
    m = mo.accumulate(bins, 30, p, q, w, origin_p=p[0], origin_q=q[0])
    counts = np.random.default_rng(5).integers(0, 3, size=(4, 30)).astype(float)
    batch = mo.umeyama(m.with_data(counts @ m.data))
    for b in range(4):
        ww = w * counts[b][bins]
        direct = umeyama(p, q, ww)
        assert batch.scale[b] == pytest.approx(direct.scale, rel=1e-10)
        np.testing.assert_allclose(batch.rotation[b], direct.rotation, atol=1e-10)
