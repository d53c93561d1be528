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
