"""Joint positions in arm_base (shoulder at the origin) from segment orientations.

- ``direct``: chain each segment's vector (0, 0, −L) rotated by its measured orientation.
- ``constrained``: project the relative rotations onto the 3/2/2 joint DoF
  (:func:`~arm_tracking.kinematics.angles.joint_angles`), then forward kinematics by the product
  of exponentials. With revolute twists through the joint centres the PoE position of a joint
  equals chaining the reconstructed segment rotations, which is what runs here (fast, vectorised);
  :func:`forward_kinematics_poe` evaluates the twist form itself and the tests hold the two equal.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from arm_tracking.geometry.twist import exp_twist
from arm_tracking.kinematics._inputs import segment_arrays
from arm_tracking.kinematics.angles import joint_angles, segment_orientations_from_angles
from arm_tracking.kinematics.model import JOINT_NAMES, POSITION_KEYS, SEGMENTS, ArmModel

FloatArray = NDArray[np.float64]

MODES: tuple[str, ...] = ('direct', 'constrained')


def _down_vector(q: FloatArray, length_m: float) -> FloatArray:
    """R(q) (0, 0, −L): minus L times the third column of the rotation matrix."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty((*q.shape[:-1], 3))
    out[..., 0] = -2.0 * length_m * (x * z + y * w)
    out[..., 1] = -2.0 * length_m * (y * z - x * w)
    out[..., 2] = -length_m * (1.0 - 2.0 * (x * x + y * y))
    return out


def joint_positions(
    model: ArmModel,
    segment_orientations: Mapping[str, npt.ArrayLike],
    mode: str = 'direct',
) -> dict[str, FloatArray]:
    """Positions (N, 3) in metres in arm_base of 'shoulder', 'elbow', 'wrist', 'hand_tip'.

    ``segment_orientations`` maps 'upper_arm', 'forearm', 'hand' to (N, 4) x, y, z, w in
    arm_base. ``mode`` is 'direct' or 'constrained' (module docstring). Samples with a zero or
    non-finite quaternion give NaN positions.
    """
    if mode not in MODES:
        raise ValueError(
            f"joint_positions: mode {mode!r} is invalid, expected 'direct' or 'constrained'"
        )
    if mode == 'constrained':
        orientations = segment_orientations_from_angles(
            model, joint_angles(model, segment_orientations)
        )
        q_upper, q_fore, q_hand = (orientations[s] for s in SEGMENTS)
    else:
        q_upper, q_fore, q_hand = segment_arrays(segment_orientations, SEGMENTS)
    lu, lf, lh = model.segment_lengths_m
    elbow = _down_vector(q_upper, lu)
    wrist = elbow + _down_vector(q_fore, lf)
    tip = wrist + _down_vector(q_hand, lh)
    return {'shoulder': np.zeros_like(elbow), 'elbow': elbow, 'wrist': wrist, 'hand_tip': tip}


def forward_kinematics_poe(model: ArmModel, angles: npt.ArrayLike) -> dict[str, FloatArray]:
    """Frames g(θ) (N, 4, 4) of shoulder, elbow, wrist and hand tip by the product of
    exponentials, g_k(θ) = exp(ξ̂₁θ₁) ··· exp(ξ̂ⱼθⱼ) g_k(0) over the joints proximal to frame k
    (paper eq. (9) with the corrected twist exponential of
    :func:`arm_tracking.geometry.twist.exp_twist`).

    The reference implementation of the constrained model (4 × 4 matrices; slower than
    :func:`joint_positions`).
    """
    theta = np.asarray(angles, dtype=np.float64)
    if theta.shape[-1:] != (len(JOINT_NAMES),):
        raise ValueError(f'joint angles: expected shape (N, 7), got {theta.shape}')
    twists = model.joint_twists()
    g0 = model.home_transforms()
    g = np.broadcast_to(np.eye(4), (*theta.shape[:-1], 4, 4)).copy()
    frames: dict[str, FloatArray] = {}
    # Joints proximal to each frame: shoulder frame moves with the 3 shoulder joints, etc.
    last_joint = {'shoulder': 3, 'elbow': 3, 'wrist': 5, 'hand_tip': 7}
    done = 0
    for key in POSITION_KEYS:
        for j in range(done, last_joint[key]):
            g = g @ exp_twist(twists[j], theta[..., j])
        done = last_joint[key]
        frames[key] = g @ g0[POSITION_KEYS.index(key)]
    return frames
