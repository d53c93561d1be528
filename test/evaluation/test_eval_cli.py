"""``arm-tracking evaluate`` end to end on real rosbag2 files (pose topics and raw IMU)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from eval_synthetic import make_session
from eval_synthetic import write_pose_bag as _pose_bag

from arm_tracking.bagio import write_bag
from arm_tracking.cli import main

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def session():
    return make_session(duration_s=20.0, offset_s=0.0123, noise_m=0.001)


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_evaluate_pose_bag_writes_the_results_folder(tmp_path, capsys, session, storage):
    bag = _pose_bag(tmp_path / 'bag', session, storage)
    out = tmp_path / 'out'
    plots = storage == 'sqlite3'  # draw the figures once: they cost seconds, not the format
    assert main(['evaluate', str(bag), '--out', str(out)] + ([] if plots else ['--no-plots'])) == 0
    captured = capsys.readouterr()
    stdout = captured.out
    assert 'aligning (xcorr in time, umeyama in space)' in captured.err  # stages on stderr
    assert 'wrist' in stdout and 'rmse' in stdout and str(out) in stdout
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['schema'] == 'arm_tracking.metrics/1'
    assert set(metrics) == {
        'schema',
        'source',
        'duration_s',
        'samples',
        'temporal',
        'spatial',
        'joints',
        'notes',
    }
    t = metrics['temporal']
    assert set(t) == {'method', 'offset_s', 'skew', 'offset_std_s', 'skew_std', 'peak_sharpness'}
    assert set(metrics['spatial']) == {
        'method',
        'scale',
        'rotation_xyzw',
        'translation',
        'scale_std',
        'rotation_std_deg',
        'translation_std',
        'rejected',
        'conditioning',
        'residual_noise_m',
        'bootstrap',
    }
    assert t['peak_sharpness'] > 3 and 0 < t['offset_std_s'] < 2e-3
    assert isinstance(metrics['notes'], list)
    s = metrics['spatial']
    assert 0 < s['scale_std'] < 2e-3 and 0 < s['rotation_std_deg'] < 0.5
    assert len(s['translation_std']) == 3 and set(s['rejected']) == set(metrics['joints'])
    assert s['conditioning'][1] > 0.05  # metres of spread across the arm axis
    assert metrics['temporal']['method'] == 'xcorr'
    assert abs(metrics['temporal']['offset_s'] - session.offset_s) < 0.5e-3
    assert metrics['spatial']['scale'] == pytest.approx(session.similarity.scale, rel=1e-3)
    assert list(metrics['joints']) == ['shoulder', 'elbow', 'wrist']
    for j in metrics['joints'].values():
        assert j['rmse']['x'] == pytest.approx(0.001, rel=0.1)  # the added noise
        assert 0 < j['rmse_std']['norm'] < 0.2 * j['rmse']['norm']
    rows = (out / 'errors.csv').read_text().splitlines()
    assert rows[0] == 't,joint,ex,ey,ez,e_norm'
    assert len(rows) - 1 == sum(j['n'] for j in metrics['joints'].values())
    _, joint, ex, ey, ez, en = rows[1].split(',')
    assert joint == 'shoulder'
    assert float(en) == pytest.approx(np.linalg.norm([float(ex), float(ey), float(ez)]), abs=2e-9)
    for name in (
        'error_shoulder.png',
        'error_elbow.png',
        'error_wrist.png',
        'trajectories_3d.png',
    ):
        assert (out / name).is_file() == plots
        if plots:
            assert (out / name).read_bytes()[:8] == PNG_SIGNATURE
    report = (out / 'report.md').read_text()
    assert '| wrist |' in report and 'xcorr' in report and 'umeyama' in report
    tum = (out / 'tum' / 'wrist_optitrack.tum').read_text().splitlines()
    assert len(tum) == metrics['joints']['wrist']['n'] and len(tum[0].split()) == 8


def test_fit_window_scores_only_the_rest(tmp_path, capsys, session):
    bag = _pose_bag(tmp_path / 'bag', session)
    out = tmp_path / 'out'
    code = main(
        [
            'evaluate',
            str(bag),
            '--out',
            str(out),
            '--quiet',
            '--no-plots',
            '--fit-window',
            '0',
            '8',
            '--spatial',
            'three-point',
            '--temporal',
            'paper',
        ]
    )
    assert code == 0
    metrics = json.loads((out / 'metrics.json').read_text())
    t0 = min(t.start_s for t in session.reference.values())
    times = np.loadtxt(out / 'errors.csv', delimiter=',', skiprows=1, usecols=0)
    assert times.min() >= t0 + 8.0
    total = len(session.reference['wrist'])
    assert 0 < metrics['joints']['wrist']['n'] < total
    assert metrics['spatial']['method'] == 'three-point'
    assert metrics['temporal']['method'] == 'paper'
    assert 'scored on the rest' in (out / 'report.md').read_text()
    assert not list(out.glob('*.png'))


def test_missing_topic_lists_what_the_bag_has(tmp_path, capsys, session):
    keep = {'/arm/shoulder/pose', '/optitrack/rigid_bodies/wrist/pose'}
    bag = _pose_bag(tmp_path / 'bag', session, only=keep)
    assert main(['evaluate', str(bag), '--out', str(tmp_path / 'o'), '--quiet']) == 1
    err = capsys.readouterr().err
    assert '/arm/elbow/pose' in err
    assert '/arm/shoulder/pose (geometry_msgs/msg/PoseStamped)' in err
    assert '/optitrack/rigid_bodies/wrist/pose (geometry_msgs/msg/PoseStamped)' in err
    assert not (tmp_path / 'o').exists()


def test_no_time_overlap_and_too_few_samples(tmp_path, capsys, session):
    bag = _pose_bag(tmp_path / 'late', session, shift_s=100.0)
    assert main(['evaluate', str(bag), '--out', str(tmp_path / 'o1'), '--quiet']) == 1
    assert 'no time overlap' in capsys.readouterr().err
    short = make_session(duration_s=0.7, gt_rate_hz=10.0)
    bag = _pose_bag(tmp_path / 'short', short)
    assert main(['evaluate', str(bag), '--out', str(tmp_path / 'o2'), '--quiet']) == 1
    assert 'too few samples' in capsys.readouterr().err


def test_bad_config_and_missing_bag_exit_with_a_message(tmp_path, capsys):
    cfg = tmp_path / 'c.yaml'
    cfg.write_text('gap_limit_s: -1\n')
    assert main(['evaluate', str(tmp_path / 'x'), '--config', str(cfg)]) == 2
    assert 'gap_limit_s' in capsys.readouterr().err
    assert main(['evaluate', str(tmp_path / 'absent'), '--quiet']) == 2
    assert 'no such bag' in capsys.readouterr().err


def test_raw_imu_bag_runs_the_kinematics_offline(tmp_path, capsys):
    from arm_tracking.simulation.session import SessionConfig, simulate_session

    sim = simulate_session(SessionConfig(duration_s=12.0, seed=3))
    bag = tmp_path / 'raw'
    write_bag(bag, sim.to_series())
    out = tmp_path / 'out'
    assert main(['evaluate', str(bag), '--out', str(out), '--quiet', '--no-plots']) == 0
    metrics = json.loads((out / 'metrics.json').read_text())
    truth = sim.ground_truth()
    assert metrics['spatial']['scale'] == pytest.approx(truth.spatial.scale, rel=0.01)
    assert metrics['joints']['wrist']['rmse']['norm'] < 0.03
    report = (out / 'report.md').read_text()
    assert 'computed offline (direct kinematics' in report


def test_motive_csv_as_the_ground_truth(tmp_path, capsys, session):
    from eval_synthetic import T0_S

    bag = _pose_bag(tmp_path / 'bag', session, only={f'/arm/{j}/pose' for j in session.estimate})
    joints = list(session.reference)
    t = session.reference['wrist'].t_s
    header = [
        'Format Version,1.23,Take Name,synthetic,Length Units,Meters',
        '',
        ',Type,' + ','.join(['Rigid Body'] * 7 * len(joints)),
        ',Name,' + ','.join(j for j in joints for _ in range(7)),
        ',ID,' + ','.join(str(k) for k, _ in enumerate(joints) for _ in range(7)),
        ',,' + ','.join((['Rotation'] * 4 + ['Position'] * 3) * len(joints)),
        'Frame,Time (Seconds),' + ','.join(['X', 'Y', 'Z', 'W', 'X', 'Y', 'Z'] * len(joints)),
    ]
    lines = []
    for n, ti in enumerate(t):
        cells = [str(n), f'{ti - T0_S:.9f}']
        for j in joints:
            p = session.reference[j].position_m[n]
            cells += ['0', '0', '0', '1', *(f'{v:.9f}' for v in p)]
        lines.append(','.join(cells))
    csv_path = tmp_path / 'take.csv'
    csv_path.write_text('\n'.join(header + lines) + '\n')
    cfg = tmp_path / 'c.yaml'
    cfg.write_text(
        f'reference_csv: {csv_path}\njoints:\n'
        + ''.join(f'  {j}: {{reference: "csv:{j}"}}\n' for j in joints)
    )
    out = tmp_path / 'out'
    code = main(
        ['evaluate', str(bag), '--config', str(cfg), '--out', str(out), '--quiet', '--no-plots']
    )
    assert code == 0, capsys.readouterr().err
    metrics = json.loads((out / 'metrics.json').read_text())
    assert abs(metrics['temporal']['offset_s'] - session.offset_s) < 0.5e-3
    assert metrics['spatial']['scale'] == pytest.approx(session.similarity.scale, rel=1e-3)
    assert 'Motive CSV' in (out / 'report.md').read_text()


def test_raw_topics_without_orientation_are_fused_or_refused(tmp_path, capsys):
    """A bag of imu/data_raw + imu/mag only: read as messages it is refused with the fix;
    with orientation_source vqf_9d it is fused on the fly; a missing magnetometer topic is
    named with what the bag has."""
    from arm_tracking.simulation.session import SessionConfig, simulate_session

    sim = simulate_session(SessionConfig(duration_s=12.0, seed=3, imu_rate_hz=100.0))
    bag = tmp_path / 'raw'
    series = sim.to_series(raw=True)
    write_bag(bag, series)
    raw_topics = {s: f'/{s}/imu/data_raw' for s in ('upper_arm', 'forearm', 'hand')}

    def config(name, **kinematics):
        path = tmp_path / f'{name}.yaml'
        path.write_text(json.dumps({'kinematics': {'imu_topics': raw_topics, **kinematics}}))
        return path

    args = ['evaluate', str(bag), '--quiet', '--no-plots']
    message = config('message')
    assert main([*args, '--config', str(message), '--out', str(tmp_path / 'o1')]) == 1
    err = capsys.readouterr().err
    assert 'carries no orientation' in err and 'orientation_source' in err
    fused = config('fused', orientation_source='vqf_9d')
    out = tmp_path / 'o2'
    assert main([*args, '--config', str(fused), '--out', str(out)]) == 0
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['joints']['wrist']['rmse']['norm'] < 0.02
    assert 'vqf_9d fusion at 100.00 Hz' in (out / 'report.md').read_text()
    elsewhere = config('elsewhere', orientation_source='vqf_9d', mag_topics={'hand': '/hand/mag'})
    assert main([*args, '--config', str(elsewhere), '--out', str(tmp_path / 'o3')]) == 1
    err = capsys.readouterr().err
    assert '/hand/mag' in err and '/hand/imu/mag (sensor_msgs/msg/MagneticField)' in err


def test_an_offset_search_longer_than_the_session_is_refused(tmp_path, capsys, session):
    """--max-offset within its range but longer than the whole session: no offset can be that
    large and the search would need more memory than the session (exit 2, nothing written)."""
    bag = _pose_bag(tmp_path / 'bag', session)
    out = tmp_path / 'out'
    assert main(['evaluate', str(bag), '--out', str(out), '--quiet', '--max-offset', '600']) == 2
    err = capsys.readouterr().err
    assert 'temporal.max_offset_s = 600 s is longer than the session' in err
    assert 'more memory than the session' in err
    assert not out.exists()


def test_figures_made_ahead_draw_the_same_pngs(tmp_path, session):
    """The forked child builds the blank figures (axes, labels, ticks) while the bag is read;
    filled in, they must give the very bytes of figures built at the end."""
    from arm_tracking.evaluation.config import EvaluationConfig
    from arm_tracking.evaluation.outputs.plots import Plots
    from arm_tracking.evaluation.pipeline import evaluate_tracks

    result = evaluate_tracks(session.estimate, session.reference, EvaluationConfig())
    ahead, late = Plots(), Plots()
    ahead.prepare()
    for writer, out in ((ahead, tmp_path / 'ahead'), (late, tmp_path / 'late')):
        out.mkdir()
        writer.write(writer.shrink(result), out, [])
    names = sorted(p.name for p in (tmp_path / 'late').iterdir())
    assert names == sorted(f for f, _ in late.files(result)) and len(names) == 4
    for name in names:
        assert (tmp_path / 'ahead' / name).read_bytes() == (tmp_path / 'late' / name).read_bytes()
