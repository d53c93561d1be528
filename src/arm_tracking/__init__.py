"""arm_tracking: IMU arm tracking evaluated against OptiTrack.

Pure logic (geometry, kinematics, protocols, evaluation, bag I/O, simulation) lives in the
subpackages and never imports rclpy; ROS 2 nodes live in :mod:`arm_tracking.nodes`.
"""

__version__ = '0.1.0'
