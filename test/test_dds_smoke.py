"""Real DDS round trips between two nodes: sensor_msgs/Imu and tf2_msgs/TFMessage."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.ros


def test_imu_round_trip_between_two_nodes(ros):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu

    talker = ros.node('smoke_talker')
    pub = talker.create_publisher(Imu, '/smoke/imu', qos_profile_sensor_data)
    received = ros.collect(Imu, '/smoke/imu', qos_profile_sensor_data)
    ros.wait_for_subscribers(pub)
    msg = Imu()
    msg.header.frame_id = 'upper_arm_imu'
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
    msg.orientation.x, msg.orientation.w = 0.6, 0.8
    msg.angular_velocity.z = 1.5
    for _ in range(20):
        pub.publish(msg)
        if received.messages:
            break
        import time

        time.sleep(0.05)
    got = received.wait_for(1)[0]
    assert got.header.frame_id == 'upper_arm_imu'
    assert (got.header.stamp.sec, got.header.stamp.nanosec) == (12, 345)
    assert (got.orientation.x, got.orientation.w) == (0.6, 0.8)
    assert got.angular_velocity.z == 1.5


def test_tf_message_round_trip_over_fallback_broadcaster(ros):
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from arm_tracking.nodes._tf import TF_QOS, transform_broadcaster

    talker = ros.node('smoke_tf_talker')
    broadcaster = transform_broadcaster(talker)
    received = ros.collect(TFMessage, '/tf', TF_QOS)
    t = TransformStamped()
    t.header.frame_id = 'arm_base'
    t.child_frame_id = 'shoulder'
    t.transform.translation.z = -0.3
    t.transform.rotation.w = 1.0
    import time

    for _ in range(40):
        broadcaster.sendTransform([t])
        if received.messages:
            break
        time.sleep(0.05)
    got = received.wait_for(1)[0].transforms[0]
    assert (got.header.frame_id, got.child_frame_id) == ('arm_base', 'shoulder')
    assert got.transform.translation.z == -0.3


def test_the_node_executor_keeps_up_with_six_sensor_streams(ros):
    """Guards the executor choice (nodes/_runtime.py): three 100 Hz and three 50 Hz streams
    with the sensor QoS the nodes use (best effort, depth 5), for 3 s. Single-threaded it takes
    all of them; rclpy's MultiThreadedExecutor (Jazzy, Kilted) took 10-15 % here, the rest
    overflowing the depth-5 queues while it busy-looped (ros2/rclpy#1452). 95 % leaves room
    for a loaded machine."""
    import time

    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import qos_profile_sensor_data

    topics = [f'/smoke/stream_{k}' for k in range(6)]
    collectors = [ros.collect(PoseStamped, t, qos_profile_sensor_data) for t in topics]
    talker = ros.node('smoke_streams')
    pubs = [talker.create_publisher(PoseStamped, t, qos_profile_sensor_data) for t in topics]
    for pub in pubs:
        ros.wait_for_subscribers(pub)
    rate_hz, ticks = 100.0, 300
    start = time.monotonic()
    for k in range(ticks):
        for n, pub in enumerate(pubs):
            if n < 3 or k % 2 == 0:
                pub.publish(PoseStamped())
        time.sleep(max(0.0, start + (k + 1) / rate_hz - time.monotonic()))
    time.sleep(0.5)  # what is in flight arrives
    sent = [ticks if n < 3 else ticks // 2 for n in range(6)]
    received = [len(c.messages) for c in collectors]
    assert all(r >= 0.95 * s for r, s in zip(received, sent, strict=True)), (received, sent)
