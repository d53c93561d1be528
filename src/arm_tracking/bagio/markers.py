"""Labeled markers from the NatNet bridge (visualization_msgs/MarkerArray on /optitrack/markers).

One MarkerArray per NatNet frame, one SPHERE per labeled marker, ``id`` = the NatNet marker id
(model id << 16 | marker index), coloured red when Motive flags the marker occluded (see
``arm_tracking.nodes.natnet_bridge``). Arrays vary in length and carry strings, so there is no
fixed layout to decode in bulk: this reads them through the rosbags deserialiser, one object
per message; the topic is small next to the IMU streams.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from arm_tracking.bagio.bag import BagError, Progress, _open_reader, _typestore
from arm_tracking.bagio.series import PoseSeries

MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'


def read_marker_tracks(
    path: Path,
    topic: str,
    marker_ids: Iterable[int],
    *,
    progress: Progress | None = None,
) -> dict[int, PoseSeries]:
    """Per requested marker id: its positions (occluded samples left out), stamped with each
    marker's header stamp, in the markers' frame. Orientation is identity."""
    from rosbags.rosbag2 import Reader

    wanted = {int(i) for i in marker_ids}
    store = _typestore()
    rows: dict[int, list[tuple[int, float, float, float]]] = {i: [] for i in wanted}
    frame_id = ''
    with _open_reader(Path(path), Reader) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        if not connections:
            have = ', '.join(sorted({c.topic for c in reader.connections}))
            raise BagError(f'{path}: no topic {topic}; the bag has: {have}')
        if connections[0].msgtype != MARKER_ARRAY:
            raise BagError(f'{path}: {topic} is {connections[0].msgtype}, not {MARKER_ARRAY}')
        total = sum(c.msgcount for c in connections)
        for done, (connection, _, raw) in enumerate(reader.messages(connections), start=1):
            msg = store.deserialize_cdr(raw, connection.msgtype)
            for m in msg.markers:
                if m.id not in wanted or (m.color.r > 0.5 and m.color.g < 0.5):
                    continue
                frame_id = frame_id or m.header.frame_id
                stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                p = m.pose.position
                rows[m.id].append((stamp, p.x, p.y, p.z))
            if progress is not None and done % 4096 == 0:
                progress(done, total)
    out = {}
    for marker_id, samples in rows.items():
        a = np.asarray(samples, dtype=np.float64).reshape(-1, 4)
        stamps = np.asarray([s[0] for s in samples], dtype=np.int64)
        q = np.tile([0.0, 0.0, 0.0, 1.0], (a.shape[0], 1))
        out[marker_id] = PoseSeries(stamps, frame_id, a[:, 1:4], q)
    return out
