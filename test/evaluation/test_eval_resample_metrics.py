"""Resampling without crossing gaps, metric definitions, config parsing, Motive CSV input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from arm_tracking.evaluation import EvaluationConfig, EvaluationError
from arm_tracking.evaluation.metrics import joint_metrics
from arm_tracking.evaluation.references.motive_csv import read_motive_csv
from arm_tracking.timeseries.resample import (
    clean_series,
    find_gaps,
    interpolate_orientations,
    interpolate_positions,
)


def test_linear_interpolation_is_exact_for_linear_motion_and_stops_at_gaps():
    t = np.r_[np.arange(0.0, 1.0, 0.01), np.arange(1.5, 2.0, 0.01)]  # 0.51 s dropout
    p = np.column_stack([t, 2 * t, -t])
    q = np.array([0.005, 0.5, 0.995, 1.2, 1.505, 1.99, 2.5, -0.1])
    out = interpolate_positions(t, p, q, gap_limit_s=0.1)
    valid = np.isfinite(out[:, 0])
    np.testing.assert_array_equal(valid, [True, True, False, False, True, True, False, False])
    np.testing.assert_allclose(out[valid], np.column_stack([q, 2 * q, -q])[valid], atol=1e-12)
    assert find_gaps(t, 0.1) == [(pytest.approx(0.99), pytest.approx(1.5))]


def test_slerp_halfway_and_invalid_across_gaps():
    t = np.array([0.0, 1.0, 5.0])
    r = Rotation.from_euler('z', [[0.0], [90.0], [90.0]], degrees=True)
    q, ok = interpolate_orientations(t, r.as_quat(), np.array([0.5, 3.0]), gap_limit_s=1.5)
    np.testing.assert_array_equal(ok, [True, False])
    assert Rotation.from_quat(q[0]).magnitude() == pytest.approx(np.radians(45.0))
    assert np.all(np.isnan(q[1]))


def test_clean_series_sorts_and_drops_bad_rows():
    t = np.array([3.0, 1.0, 2.0, 2.0, np.nan])
    v = np.array([[3.0], [1.0], [2.0], [2.5], [9.0]])
    v[0, 0] = np.inf
    tc, vc, dropped = clean_series(t, v, 'x')
    np.testing.assert_array_equal(tc, [1.0, 2.0])
    np.testing.assert_array_equal(vc[:, 0], [1.0, 2.0])
    assert dropped == 3


def test_joint_metrics_definitions():
    e = np.array([[0.003, 0.0, -0.004], [-0.003, 0.0, 0.004], [0.003, 0.0, 0.0]])
    m = joint_metrics(e)
    assert set(m) == {'n', 'rmse', 'mean', 'std', 'max_abs', 'median_norm', 'p95_norm'}
    assert set(m['rmse']) == {'x', 'y', 'z', 'norm'} and set(m['mean']) == {'x', 'y', 'z'}
    assert m['n'] == 3
    assert m['rmse']['x'] == pytest.approx(0.003)
    assert m['rmse']['norm'] == pytest.approx(np.sqrt((0.025e-3 * 2 + 0.009e-3) / 3))
    assert m['mean']['x'] == pytest.approx(0.001)
    assert m['rmse']['x'] ** 2 == pytest.approx(m['mean']['x'] ** 2 + m['std']['x'] ** 2)
    assert m['max_abs'] == pytest.approx({'x': 0.003, 'y': 0.0, 'z': 0.004, 'norm': 0.005})
    assert m['median_norm'] == pytest.approx(0.005)


def test_config_defaults_match_the_documented_yaml(repo_root):
    from_file = EvaluationConfig.from_yaml(repo_root / 'config' / 'evaluate.yaml')
    assert from_file == EvaluationConfig()
    assert from_file.temporal.paper_weights == {'shoulder': 0.6, 'elbow': 0.3, 'wrist': 0.1}


def test_config_errors_name_the_key(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('spatial: {method: umeyama, colour: red}\n')
    with pytest.raises(EvaluationError, match=r'unknown key.*colour'):
        EvaluationConfig.from_yaml(bad)
    bad.write_text('temporal: {method: magic}\n')
    with pytest.raises(EvaluationError, match=r"temporal\.method = 'magic'"):
        EvaluationConfig.from_yaml(bad)
    bad.write_text('fit_window_s: [5, 1]\n')
    with pytest.raises(EvaluationError, match='fit_window_s'):
        EvaluationConfig.from_yaml(bad)
    ok = tmp_path / 'ok.yaml'
    ok.write_text('joints:\n  wrist: {reference: /optitrack/rigid_bodies/hand/pose}\n')
    c = EvaluationConfig.from_yaml(ok)
    assert list(c.joints) == ['wrist']
    assert c.joints['wrist'].estimate == '/arm/wrist/pose'
    assert c.joints['wrist'].reference == '/optitrack/rigid_bodies/hand/pose'


MOTIVE_CSV = (
    'Format Version,1.23,Take Name,Take 1,Capture Frame Rate,120.000000,Rotation Type,'
    'Quaternion,Length Units,Millimeters,Coordinate Space,Global\n'
    """

,Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body
,Name,wrist,wrist,wrist,wrist,wrist,wrist,wrist,wrist
,ID,1,1,1,1,1,1,1,1
,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error
Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,
0,0.000000,0,0,0,1,100.0,200.0,300.0,0.1
1,0.008333,0,0,0,1,101.0,201.0,301.0,0.1
2,0.016667,,,,,,,,
"""
)


def test_motive_csv_rigid_body_positions_in_metres(tmp_path):
    path = tmp_path / 'take.csv'
    path.write_text(MOTIVE_CSV)
    csv = read_motive_csv(path)
    assert csv.header['Length Units'] == 'Millimeters'
    np.testing.assert_allclose(csv.t_s, [0.0, 0.008333, 0.016667])
    np.testing.assert_allclose(
        csv.positions_m['wrist'][:2], [[0.1, 0.2, 0.3], [0.101, 0.201, 0.301]]
    )
    assert np.all(np.isnan(csv.positions_m['wrist'][2]))  # not tracked in that frame
    path.write_text('time,x\n0,1\n')
    with pytest.raises(EvaluationError, match='not a Motive CSV'):
        read_motive_csv(path)


def test_fft_cross_correlation_matches_scipy():
    from scipy.signal import correlate

    from arm_tracking.evaluation.temporal.signals import cross_correlation

    rng = np.random.default_rng(5)
    a, b = rng.normal(size=301), rng.normal(size=173)
    np.testing.assert_allclose(cross_correlation(a, b), correlate(a, b, 'full'), atol=1e-10)


def test_circular_cross_correlation_matches_an_fft_of_the_signals_own_length():
    from arm_tracking.evaluation.temporal.signals import circular_cross_correlation

    rng = np.random.default_rng(6)
    for n in (1, 2, 7, 2 * 857):  # 857: prime, the FFT of that length takes its slow path
        a, b = rng.normal(size=n), rng.normal(size=n)
        direct = np.fft.irfft(np.fft.rfft(a) * np.conj(np.fft.rfft(b)), n)
        np.testing.assert_allclose(circular_cross_correlation(a, b), direct, atol=1e-9)
        k = n // 3  # and the definition, at one lag
        assert circular_cross_correlation(a, b)[k] == pytest.approx(
            sum(a[(m + k) % n] * b[m] for m in range(n))
        )
    with pytest.raises(ValueError, match='lengths 3 and 4'):
        circular_cross_correlation(np.ones(3), np.ones(4))


def test_vectorised_text_matches_printf_formatting():
    from arm_tracking.evaluation.textformat import Choice, Fixed, format_rows

    rng = np.random.default_rng(8)
    n = 5000
    t = 1.7e9 + np.sort(rng.uniform(0, 600, n))
    e = rng.normal(scale=0.05, size=(n, 2))
    e[:4] = [[0.0, 12.5], [-3.25, 99.999999999], [1e-9, -1e-9], [-0.123456789, 0.0]]
    j = rng.integers(0, 3, n)
    names = ['shoulder', 'elbow', 'wrist']
    text = format_rows(
        [Fixed(t, 6), ',', Choice(j, names), ',', Fixed(e[:, 0], 9), ' ', Fixed(e[:, 1], 9), ';'],
        n,
    ).decode()
    printf = '%.6f,%s,%.9f %.9f;\n'  # the reference: printf-style formatting
    expected = ''.join(printf % (t[i], names[j[i]], e[i, 0], e[i, 1]) for i in range(n))
    # identical text except where printf keeps a '-' on a value that rounds to zero, or rounds
    # an exact half the other way (both within the last printed digit)
    mismatched = [
        (a, b) for a, b in zip(text.splitlines(), expected.splitlines(), strict=True) if a != b
    ]
    assert len(mismatched) <= n // 1000
    assert text.startswith(printf % (t[0], names[j[0]], 0.0, 12.5))
    assert '\n' + printf % (t[1], names[j[1]], -3.25, 99.999999999) in text


def test_text_of_pieces_whose_rows_share_leading_digits_matches_printf():
    """Leading digits common to a piece's rows are written once: pieces of 7 rows where all,
    some or none of the whole digits agree, a carry across a power of ten included."""
    from arm_tracking.evaluation.textformat import Fixed, format_rows

    rng = np.random.default_rng(12)
    t = np.r_[
        1699999999.0 + np.sort(rng.uniform(0, 2, 40)),  # 1699999999 -> 1700000000 within pieces
        [1699999999.9999996, 1699999999.9999999],  # round up across the power of ten
        np.full(9, 12.25),  # one value: every digit shared
        rng.uniform(0, 1, 20),  # whole part 0 throughout
        rng.uniform(0, 10**6, 20),  # nothing shared
    ]
    e = rng.normal(scale=0.4, size=t.shape[0])
    text = format_rows([Fixed(t, 6), ' ', Fixed(e, 9)], t.shape[0], chunk_rows=7).decode()
    expected = ''.join(f'{a:.6f} {b:.9f}\n' for a, b in zip(t, e, strict=True))
    assert text == expected


def test_parabolic_minimum_is_exact_on_a_parabola_and_falls_back_elsewhere():
    from arm_tracking.evaluation.temporal.signals import parabolic_minimum

    calls = []

    def parabola(x):
        calls.append(x)
        return (x - 0.0123) ** 2 + 5.0

    assert parabolic_minimum(parabola, 0.0, 0.05, 1e-7) == pytest.approx(0.0123, abs=1e-7)
    assert len(calls) <= 7  # golden section needs ~28 for 1e-7 of 0.05
    # not a parabola (a |x| kink): still converges, through golden section if need be
    assert parabolic_minimum(lambda x: abs(x - 0.031), 0.0, 0.05, 1e-7) == pytest.approx(
        0.031, abs=1e-6
    )


def test_period_averaged_speed_has_no_ripple_with_the_sample_period():
    """Speed of interpolated noisy positions is noisier at sample instants than between them;
    the xcorr refinement reads the speed averaged over two periods, whose noise does not
    depend on where in the sample period it is read (else the offset locks onto that ripple)."""
    from arm_tracking.evaluation.temporal.signals import period_averaged_speed, speed
    from arm_tracking.timeseries.track import Track

    rng = np.random.default_rng(4)
    period = 1 / 400
    t = np.arange(0, 20, period)
    p = np.stack([0.1 * t, 0 * t, 0 * t], axis=1) + rng.normal(0, 1e-3, (t.shape[0], 3))
    track = Track.cleaned(t, p, 'wrist')
    smooth = period_averaged_speed(track, 0.02, 0.1)
    query = np.arange(1.0, 19.0, 0.01)

    def noise(values):
        return float(np.nanstd(values))

    raw_at_samples, raw_between = (
        noise(speed(track, query + f * period, 0.02, 0.1)) for f in (0.0, 0.5)
    )
    smooth_at_samples, smooth_between = (noise(smooth(query + f * period)) for f in (0.0, 0.5))
    assert raw_at_samples / raw_between > 1.3  # the ripple is real
    assert abs(smooth_at_samples / smooth_between - 1.0) < 0.03
    assert np.nanmean(smooth(query)) == pytest.approx(0.1, rel=0.1)  # |v| of noisy v: biased up
    assert np.nanmean(smooth(query)) <= np.nanmean(speed(track, query, 0.02, 0.1))


def test_grid_speed_is_the_speed_at_the_grid_times_with_or_without_a_whole_shift():
    from arm_tracking.evaluation.temporal.signals import grid, grid_speed, speed
    from arm_tracking.timeseries.track import Track

    rng = np.random.default_rng(9)
    t = np.cumsum(rng.uniform(0.002, 0.003, 4000))
    t = np.r_[t[:2000], t[2000:] + 0.5]  # a 0.5 s gap: NaN speeds around it
    track = Track.cleaned(t, rng.normal(size=(t.shape[0], 3)), 'wrist')
    for step, h in ((0.01, 0.02), (0.01, 0.025), (0.003, 0.02)):  # shifts 2, none, none
        g = grid(track.start_s + h, track.end_s - h, step)
        fast, plain = grid_speed(track, g, step, h, 0.1), speed(track, g, h, 0.1)
        np.testing.assert_array_equal(np.isnan(fast), np.isnan(plain))
        assert np.isnan(plain).any() and not np.isnan(plain).all()
        np.testing.assert_allclose(fast, plain, rtol=1e-9, atol=1e-12, equal_nan=True)


def test_period_averaged_speed_reads_alike_inside_and_across_its_edges():
    """Queries all inside the averaged grid take a path without masks; mixed with queries
    outside (NaN there) the inside ones read the same, and a gap reads NaN either way."""
    from arm_tracking.evaluation.temporal.signals import period_averaged_speed
    from arm_tracking.timeseries.track import Track

    rng = np.random.default_rng(10)
    period = 1 / 400
    t = np.arange(0, 10, period)
    t = t[(t < 4.0) | (t > 4.5)]  # a gap
    p = np.stack([np.sin(t), np.cos(2 * t), 0 * t], axis=1) + rng.normal(0, 1e-4, (t.shape[0], 3))
    at = period_averaged_speed(Track.cleaned(t, p, 'wrist'), 0.02, 0.1)
    inside = np.linspace(0.5, 9.5, 2001)
    mixed = np.r_[-1.0, inside, 11.0]
    alone, together = at(inside), at(mixed)
    np.testing.assert_allclose(together[1:-1], alone, rtol=1e-12, equal_nan=True)
    assert np.isnan(together[[0, -1]]).all()
    in_gap = (inside > 4.0) & (inside < 4.5)
    clear = (inside < 4.0 - 0.05) | (inside > 4.5 + 0.05)  # beyond the half window and average
    assert np.isnan(alone[in_gap]).all() and not np.isnan(alone[clear]).any()
    v = np.hypot(np.cos(inside), 2 * np.sin(2 * inside))  # the true speed
    np.testing.assert_allclose(alone[clear], v[clear], atol=0.01)


def test_interpolation_is_valid_exactly_where_bracket_says_on_random_tracks():
    from arm_tracking.timeseries.resample import bracket

    rng = np.random.default_rng(1)
    for trial in range(300):
        n = int(rng.integers(2, 400))
        t = np.cumsum(rng.uniform(0.001, 0.3, n))  # gaps of all sizes around the 0.15 s limit
        p = rng.normal(size=(n, 3))
        q = np.sort(rng.uniform(t[0] - 0.5, t[-1] + 0.5, int(rng.integers(1, 30))))
        if trial % 3 == 0:  # queries on sample times, where the interval choice matters
            q = np.sort(np.r_[q, t[rng.integers(0, n, 5)]])
        out = interpolate_positions(t, p, q, gap_limit_s=0.15)
        left, f, valid = bracket(t, q, 0.15)
        expected = p[left] * (1 - f[:, None]) + p[np.minimum(left + 1, n - 1)] * f[:, None]
        np.testing.assert_array_equal(np.isnan(out[:, 0]), ~valid)
        np.testing.assert_allclose(out[valid], expected[valid], atol=1e-12)


@pytest.mark.parametrize('shared_stamps', [True, False])
def test_errors_csv_rows_are_sorted_by_time_then_joint(tmp_path, shared_stamps):
    """Joints of one OptiTrack frame (one stamp each) interleave without a sort; joints with
    stamps of their own, or a sample left out of one, are merged by time, ties in joint order.
    Small pieces of rows make every piece boundary fall somewhere new."""
    from types import SimpleNamespace

    from arm_tracking.evaluation.outputs.errors_csv import write_errors_csv
    from arm_tracking.evaluation.pipeline import JointResult

    rng = np.random.default_rng(13)
    base = 1.7e9 + np.arange(200) / 240.0
    joints = {}
    for k, name in enumerate(('shoulder', 'elbow', 'wrist')):
        t = base if shared_stamps else np.sort(base + rng.uniform(0, 1 / 240.0) * (k > 0))
        estimate, reference = rng.normal(size=(200, 3)), rng.normal(size=(200, 3))
        scored = np.ones(200, dtype=bool)
        if not shared_stamps and k == 2:
            scored[50:60] = False
        joints[name] = JointResult(t, estimate, estimate, reference, scored)
    path = tmp_path / 'errors.csv'
    write_errors_csv(SimpleNamespace(joints=joints), path, chunk_rows=37)
    rows = path.read_text().splitlines()
    expected = sorted(
        (float(r.t_s[i]), k, name, r.error_m[i])
        for k, (name, r) in enumerate(joints.items())
        for i in np.flatnonzero(r.scored)
    )
    assert rows[0] == 't,joint,ex,ey,ez,e_norm' and len(rows) - 1 == len(expected)
    for line, (t, _, name, e) in zip(rows[1:], expected, strict=True):
        fields = line.split(',')
        assert fields[1] == name and float(fields[0]) == pytest.approx(t, abs=1e-6)
        np.testing.assert_allclose([float(v) for v in fields[2:5]], e, atol=1e-9)


def test_table_text_with_a_nul_byte_is_refused():
    """NUL marks the positions a table leaves out: a literal or word holding one would vanish
    from the text, so it is refused with the text named."""
    from arm_tracking.evaluation.textformat import Choice, Fixed, format_rows

    with pytest.raises(ValueError, match="'a\\\\x00b'"):
        format_rows([Fixed(np.ones(3), 2), 'a\0b'], 3)
    with pytest.raises(ValueError, match='NUL'):
        format_rows([Choice(np.zeros(3, dtype=np.intp), ['x\0'])], 3)
    assert format_rows([Choice(np.array([1, 0]), ['ab', 'c']), ';'], 2) == b'c;\nab;\n'
