"""TF publishing: ``tf2_ros`` broadcasters where tf2_ros is importable (any ROS 2 install),
otherwise the identical ``tf2_msgs/TFMessage`` stream with tf2's QoS.

Why the fallback: the PyPI Kilted wheels this project tests with have no tf2_ros, but do have
(after tools/setup_env.sh builds it) tf2_msgs, so the same bytes reach ``/tf`` over real DDS.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# tf2_ros defaults (tf2_ros/qos.py): /tf depth 100 volatile, /tf_static depth 1 transient local.
TF_QOS = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
TF_STATIC_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


class _FallbackBroadcaster:
    def __init__(self, node: Any) -> None:
        from tf2_msgs.msg import TFMessage

        self._msg_type = TFMessage
        self._pub = node.create_publisher(TFMessage, '/tf', TF_QOS)

    def sendTransform(self, transforms: Any) -> None:  # noqa: N802 (tf2_ros API name)
        items = list(transforms) if isinstance(transforms, Sequence) else [transforms]
        self._pub.publish(self._msg_type(transforms=items))


class _FallbackStaticBroadcaster:
    """Latches the union of all static transforms, keyed by child frame, as tf2_ros does."""

    def __init__(self, node: Any) -> None:
        from tf2_msgs.msg import TFMessage

        self._msg_type = TFMessage
        self._pub = node.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
        self._by_child: dict[str, Any] = {}

    def sendTransform(self, transforms: Any) -> None:  # noqa: N802 (tf2_ros API name)
        items = list(transforms) if isinstance(transforms, Sequence) else [transforms]
        for t in items:
            self._by_child[t.child_frame_id] = t
        self._pub.publish(self._msg_type(transforms=list(self._by_child.values())))


def transform_broadcaster(node: Any) -> Any:
    """An object with ``sendTransform(TransformStamped | list)`` publishing on ``/tf``."""
    try:
        from tf2_ros import TransformBroadcaster
    except ImportError:
        return _FallbackBroadcaster(node)
    return TransformBroadcaster(node)


def static_transform_broadcaster(node: Any) -> Any:
    """An object with ``sendTransform(TransformStamped | list)`` publishing on ``/tf_static``."""
    try:
        from tf2_ros import StaticTransformBroadcaster
    except ImportError:
        return _FallbackStaticBroadcaster(node)
    return StaticTransformBroadcaster(node)
