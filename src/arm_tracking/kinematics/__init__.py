"""Arm kinematics: the 7-DoF product-of-exponentials arm model, joint angles, joint positions and
the N-pose calibration (pure numpy, no rclpy).

- :mod:`.model`: frames, joint axes and signs, twists at the N-pose, left/right mirroring.
- :mod:`.angles`: the 3/2/2 decomposition and its gimbal rule; angles → segment orientations.
- :mod:`.positions`: ``direct`` and ``constrained`` joint positions; the PoE reference.
- :mod:`.calibration`: mounting rotations, N-pose (and two-pose) heading alignment, torso.
- :mod:`.sync`, :mod:`.npose`, :mod:`.tracker`: the live node's per-sample pieces.

Offline functions take (N, 4) x, y, z, w arrays and process them in cache-sized chunks.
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
