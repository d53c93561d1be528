"""Labeled markers (visualization_msgs/MarkerArray, as natnet_bridge publishes them) from a bag,
and a joint mapped to a marker in the evaluation config."""

from __future__ import annotations

import json

import numpy as np
import pytest
from rosbags.rosbag2 import Writer

from arm_tracking.bagio import BagError, PoseSeries, write_bag
from arm_tracking.bagio.bag import _typestore
from arm_tracking.bagio.markers import read_marker_tracks

T0_NS = 1_700_000_000_000_000_000


def _marker_array(store, stamp_ns, markers):
    Time = store.types['builtin_interfaces/msg/Time']
    Header = store.types['std_msgs/msg/Header']
    Marker = store.types['visualization_msgs/msg/Marker']
    MarkerArray = store.types['visualization_msgs/msg/MarkerArray']
    Pose = store.types['geometry_msgs/msg/Pose']
    Point = store.types['geometry_msgs/msg/Point']
    Quat = store.types['geometry_msgs/msg/Quaternion']
    Vector3 = store.types['geometry_msgs/msg/Vector3']
    Color = store.types['std_msgs/msg/ColorRGBA']
    Duration = store.types['builtin_interfaces/msg/Duration']
    Image = store.types['sensor_msgs/msg/CompressedImage']
    MeshFile = store.types['visualization_msgs/msg/MeshFile']
    empty = np.zeros(0, dtype=np.uint8)
    header = Header(Time(stamp_ns // 10**9, stamp_ns % 10**9), 'optitrack')
    out = []
    for marker_id, ns, position, occluded in markers:
        color = Color(1.0, 0.0, 0.0, 1.0) if occluded else Color(0.0, 1.0, 0.0, 1.0)
        out.append(
            Marker(
                header=header,
                ns=ns,
                id=marker_id,
                type=Marker.SPHERE,
                action=Marker.ADD,
                pose=Pose(Point(*position), Quat(0.0, 0.0, 0.0, 1.0)),
                scale=Vector3(0.01, 0.01, 0.01),
                color=color,
                lifetime=Duration(0, 100_000_000),
                frame_locked=False,
                points=[],
                colors=[],
                texture_resource='',
                texture=Image(header, '', empty),
                uv_coordinates=[],
                text='',
                mesh_resource='',
                mesh_file=MeshFile('', empty),
                mesh_use_embedded_materials=False,
            )
        )
    return MarkerArray(out)


def _write_markers(path, frames):
    store = _typestore()
    with Writer(path, version=9) as writer:
        conn = writer.add_connection(
            '/optitrack/markers', 'visualization_msgs/msg/MarkerArray', typestore=store
        )
        for stamp, markers in frames:
            raw = store.serialize_cdr(
                _marker_array(store, stamp, markers), 'visualization_msgs/msg/MarkerArray'
            )
            writer.write(conn, stamp, raw)


def test_marker_tracks_keep_visible_samples_of_the_requested_ids(tmp_path):
    frames = [
        (
            T0_NS + k * 10_000_000,
            [
                (65537, 'wrist', (0.1 * k, 0.0, 1.0), k == 3),
                (65538, 'wrist_long_name', (0.0, 0.2 * k, 1.0), False),
            ],
        )
        for k in range(6)
    ]
    _write_markers(tmp_path / 'bag', frames)
    tracks = read_marker_tracks(tmp_path / 'bag', '/optitrack/markers', [65537, 65538, 7])
    a, b = tracks[65537], tracks[65538]
    assert isinstance(a, PoseSeries) and a.frame_id == 'optitrack'
    np.testing.assert_array_equal(a.stamp_ns, [T0_NS + k * 10_000_000 for k in (0, 1, 2, 4, 5)])
    np.testing.assert_allclose(a.position_m[:, 0], [0.0, 0.1, 0.2, 0.4, 0.5])
    assert len(b) == 6 and len(tracks[7]) == 0
    with pytest.raises(BagError, match='no topic /markers'):
        read_marker_tracks(tmp_path / 'bag', '/markers', [1])


def test_evaluation_with_a_joint_mapped_to_a_labeled_marker(tmp_path):
    from arm_tracking.cli import main

    # An arm pose stream and the same points as markers (identity transform, offset 0).
    n = 400
    t_ns = T0_NS + np.arange(n) * 10_000_000
    angle = np.linspace(0, 4 * np.pi, n)
    joints = {
        'shoulder': np.column_stack([0 * angle, 0 * angle, 0 * angle]),
        'elbow': np.column_stack([0.3 * np.sin(angle), 0 * angle, -0.3 * np.cos(angle)]),
        'wrist': np.column_stack(
            [
                0.3 * np.sin(angle) + 0.25 * np.cos(2 * angle),
                0.25 * np.sin(2 * angle),
                -0.3 * np.cos(angle),
            ]
        ),
    }
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    poses = {f'/arm/{j}/pose': PoseSeries(t_ns, 'arm_base', p, q) for j, p in joints.items()}
    poses.update(
        {
            f'/optitrack/rigid_bodies/{j}/pose': PoseSeries(t_ns, 'optitrack', p, q)
            for j, p in joints.items()
            if j != 'wrist'
        }
    )
    bag = tmp_path / 'bag'
    write_bag(bag, poses)
    # a second bag holds the markers; copy them in with rosbags as the bridge would record
    store = _typestore()
    frames = [
        (int(t), [(65537, 'wrist', tuple(joints['wrist'][k]), False)]) for k, t in enumerate(t_ns)
    ]
    _write_markers(tmp_path / 'markers', frames)
    from rosbags.rosbag2 import Reader

    merged = tmp_path / 'merged'
    with Reader(bag) as r1, Reader(tmp_path / 'markers') as r2, Writer(merged, version=9) as w:
        conns = {}
        for c in [*r1.connections, *r2.connections]:
            conns[c.topic] = w.add_connection(c.topic, c.msgtype, typestore=store)
        for reader in (r1, r2):
            for c, stamp, raw in reader.messages():
                w.write(conns[c.topic], stamp, raw)
    cfg = tmp_path / 'c.yaml'
    cfg.write_text(
        'joints:\n  shoulder: {}\n  elbow: {}\n  wrist: {reference: "marker:65537"}\n'
        'temporal: {method: none}\n'
    )
    out = tmp_path / 'out'
    assert (
        main(
            [
                'evaluate',
                str(merged),
                '--config',
                str(cfg),
                '--out',
                str(out),
                '--quiet',
                '--no-plots',
            ]
        )
        == 0
    )
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['joints']['wrist']['n'] == n
    assert metrics['joints']['wrist']['rmse']['norm'] < 1e-9
    assert metrics['spatial']['scale'] == pytest.approx(1.0, abs=1e-9)
