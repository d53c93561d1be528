"""Arm kinematics: the 7-DoF product-of-exponentials arm model, joint angles, joint positions and
the N-pose calibration (pure numpy, no rclpy). Conventions: :mod:`.model`, :mod:`.angles`.
"""

from arm_tracking.kinematics.angles import joint_angles, segment_orientations_from_angles
from arm_tracking.kinematics.calibration import Calibration, CalibrationError
from arm_tracking.kinematics.model import (
    JOINT_NAMES,
    JOINTS,
    POSITION_KEYS,
    SEGMENTS,
    SIDES,
    ArmModel,
)
from arm_tracking.kinematics.positions import (
    MODES,
    forward_kinematics_poe,
    joint_angles_and_positions,
    joint_positions,
)

__all__ = [
    'JOINTS',
    'JOINT_NAMES',
    'MODES',
    'POSITION_KEYS',
    'SEGMENTS',
    'SIDES',
    'ArmModel',
    'Calibration',
    'CalibrationError',
    'forward_kinematics_poe',
    'joint_angles',
    'joint_angles_and_positions',
    'joint_positions',
    'segment_orientations_from_angles',
]
