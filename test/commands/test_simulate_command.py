"""`arm-tracking simulate`: a rosbag2 with raw IMU and OptiTrack topics, ground truth beside it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from arm_tracking.bagio import ImuSeries, PoseSeries, list_topics, read_bag
from arm_tracking.cli import main

ARGS = ['--duration', '5', '--seed', '3', '--imu-rate', '100', '--optitrack-rate', '120']


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp('sim') / 'session'
    assert main(['simulate', '--out', str(out), *ARGS]) == 0
    return out


def test_bag_has_the_live_topics_and_frames(bag: Path) -> None:
    topics = list_topics(bag)
    for segment in ('upper_arm', 'forearm', 'hand'):
        assert topics[f'/{segment}/imu/data'] == 'sensor_msgs/msg/Imu'
    for joint in ('shoulder', 'elbow', 'wrist'):
        assert topics[f'/optitrack/rigid_bodies/{joint}/pose'] == 'geometry_msgs/msg/PoseStamped'
    data = read_bag(bag)
    imu = data['/forearm/imu/data']
    assert isinstance(imu, ImuSeries)
    assert imu.frame_id == 'forearm_imu'
    assert len(imu) == 501
    np.testing.assert_allclose(np.diff(imu.stamp_ns), 1e7)
    pose = data['/optitrack/rigid_bodies/wrist/pose']
    assert isinstance(pose, PoseSeries) and pose.frame_id == 'optitrack'


def test_ground_truth_transform_and_clock_explain_the_optitrack_poses(bag: Path) -> None:
    truth = json.loads((bag / 'ground_truth.json').read_text())
    assert truth['schema'] == 'arm_tracking.ground_truth/1'
    arrays = np.load(bag / 'ground_truth.npz')
    spatial, temporal = truth['spatial'], truth['temporal']
    pose = read_bag(bag, ['/optitrack/rigid_bodies/elbow/pose'])[
        '/optitrack/rigid_bodies/elbow/pose'
    ]
    assert isinstance(pose, PoseSeries)
    # instant of each OptiTrack frame on the IMU clock, from the stated offset and skew
    t0 = temporal['reference_stamp_ns']
    t_opt = (pose.stamp_ns - t0) * 1e-9
    t_imu = (t_opt - temporal['offset_s']) / (1.0 + temporal['skew'])
    imu_t = (arrays['imu_stamp_ns'] - t0) * 1e-9
    elbow = np.stack(
        [np.interp(t_imu, imu_t, arrays['arm_base/elbow'][:, k]) for k in range(3)], axis=1
    )
    rotation = Rotation.from_quat(spatial['rotation_xyzw'])
    expected = spatial['scale'] * rotation.apply(elbow) + np.asarray(spatial['translation'])
    error = np.linalg.norm(pose.position_m - expected, axis=1)
    assert np.median(error) < 1e-3
    # the bag is Z-up (as the bridge publishes): the hanging arm points down −z in the N-pose
    wrist = read_bag(bag, ['/optitrack/rigid_bodies/wrist/pose'])[
        '/optitrack/rigid_bodies/wrist/pose'
    ]
    shoulder = read_bag(bag, ['/optitrack/rigid_bodies/shoulder/pose'])
    down = wrist.position_m[0] - shoulder['/optitrack/rigid_bodies/shoulder/pose'].position_m[0]
    assert down[2] / np.linalg.norm(down) < -0.99


def test_same_seed_writes_the_same_session(bag: Path, tmp_path: Path) -> None:
    again = tmp_path / 'again'
    assert main(['simulate', '--out', str(again), *ARGS]) == 0
    a, b = read_bag(bag), read_bag(again)
    for topic in a:
        np.testing.assert_array_equal(a[topic].stamp_ns, b[topic].stamp_ns)
        np.testing.assert_array_equal(a[topic].orientation_xyzw, b[topic].orientation_xyzw)


def test_refuses_to_overwrite(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(['simulate', '--out', str(bag), *ARGS]) == 2
    assert 'exists already' in capsys.readouterr().err


def test_torso_option_adds_the_torso_imu_and_moves_the_shoulder(tmp_path: Path) -> None:
    from arm_tracking.simulation.session import read_ground_truth

    out = tmp_path / 'torso'
    assert main(['simulate', '--out', str(out), '--torso', '--duration', '12', *ARGS[2:]]) == 0
    assert list_topics(out)['/torso/imu/data'] == 'sensor_msgs/msg/Imu'
    summary, arrays = read_ground_truth(out)
    assert summary['torso'] is True and 'torso' in summary['imus']
    # arm_base moves with the trunk: the shoulder stays at its origin there, not in optitrack
    np.testing.assert_allclose(arrays['arm_base/shoulder'], 0.0, atol=1e-12)
    shoulder = arrays['optitrack/shoulder']
    assert np.ptp(shoulder, axis=0).max() > 0.01


def test_read_ground_truth_names_a_bag_without_it(tmp_path: Path) -> None:
    from arm_tracking.simulation.session import read_ground_truth

    with pytest.raises(FileNotFoundError, match=r'ground_truth\.json'):
        read_ground_truth(tmp_path)
