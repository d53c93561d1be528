"""Joint angles from segment orientations and back (the 3/2/2-DoF decomposition).

Conventions (axes and signs in :mod:`arm_tracking.kinematics.model`):

- Shoulder: R_upper = exp(ω̂₁θ₁) exp(ω̂₂θ₂) exp(ω̂₃θ₃), flexion → abduction → internal rotation
  (the PoE order, i.e. intrinsic rotations about the N-pose axes). Flexion and rotation lie in
  (−π, π], abduction in [−π/2, π/2].
- Elbow: R_upper⁻¹ R_forearm = exp(ω̂₄θ₄) exp(ω̂ₘθₘ) exp(ω̂₅θ₅); θₘ (varus/valgus about the
  dropped axis) is not a degree of freedom and is discarded.
- Wrist: R_forearm⁻¹ R_hand = exp(ω̂₆θ₆) exp(ω̂₇θ₇) exp(ω̂ₜθₜ); the twist θₜ about the hand's long
  axis is discarded.

Gimbal configurations: the first and third axis of a decomposition align when the middle angle
is ±π/2 (for the shoulder: abduction ±90°, the arm horizontal to the side, e.g. the T-pose).
There only θ₁ ± θ₃ is defined; the decomposition then returns θ₃ = 0 and puts the whole rotation
into θ₁, so angles → orientation still reproduces the input rotation. The switch happens when
|cos θ₂| < GIMBAL_COS; close to it, the ordinary formulas remain accurate to about 1e-8 rad.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from arm_tracking.geometry import quaternion as quat
from arm_tracking.kinematics._inputs import segment_arrays
from arm_tracking.kinematics.model import JOINT_NAMES, SEGMENTS, ArmModel

FloatArray = NDArray[np.float64]

GIMBAL_COS = 1e-8


def _conj_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """a⁻¹ ⊗ b for unit quaternions: the rotation of frame b relative to frame a."""
    return quat.multiply(quat.conjugate(a), b)


def three_axis_angles(
    q: FloatArray, axes: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """θ₁, θ₂, θ₃ with exp(â₁θ₁) exp(â₂θ₂) exp(â₃θ₃) = R(q) for mutually orthogonal unit axes.

    With P = [a₁ a₂ a₃] and d = det P, Q = dP is a rotation and Qᵀ R Q = Rx(dθ₁) Ry(dθ₂) Rz(dθ₃);
    the quaternion of Qᵀ R Q has vector part Qᵀ u, so one x-y-z decomposition serves every axis
    set (right and left arm alike). Gimbal handling: module docstring.
    """
    d = float(np.linalg.det(axes.T))
    u = q[..., :3]
    x = d * (u @ axes[0])
    y = d * (u @ axes[1])
    z = d * (u @ axes[2])
    w = q[..., 3]
    sin_b = 2.0 * (x * z + y * w)
    minus_r12 = 2.0 * (x * w - y * z)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    cos_b = np.hypot(minus_r12, r22)
    alpha = np.arctan2(minus_r12, r22)
    beta = np.arctan2(sin_b, cos_b)
    gamma = np.arctan2(2.0 * (z * w - x * y), 1.0 - 2.0 * (y * y + z * z))
    gimbal = cos_b < GIMBAL_COS
    if np.any(gimbal):
        # At β = ±π/2, R = Rx(α ± γ) Ry(±π/2): keep γ = 0 and α = atan2(±R10, R11).
        s = np.sign(sin_b)
        r10 = 2.0 * (x * y + z * w)
        r11 = 1.0 - 2.0 * (x * x + z * z)
        alpha = np.where(gimbal, np.arctan2(s * r10, r11), alpha)
        gamma = np.where(gimbal, 0.0, gamma)
    return d * alpha, d * beta, d * gamma


def joint_angles(model: ArmModel, segment_orientations: Mapping[str, npt.ArrayLike]) -> FloatArray:
    """The 7 joint angles (N, 7) in rad, JOINT_NAMES order, from segment orientations in arm_base.

    ``segment_orientations`` maps 'upper_arm', 'forearm', 'hand' to (N, 4) x, y, z, w (a single
    (4,) sample gives (7,)). Samples with a zero or non-finite quaternion give NaN angles.
    """
    q_upper, q_fore, q_hand = segment_arrays(segment_orientations, SEGMENTS)
    axes = model.joint_axes
    dropped = model.dropped_axes
    out = np.empty((*q_upper.shape[:-1], len(JOINT_NAMES)))
    out[..., 0], out[..., 1], out[..., 2] = three_axis_angles(q_upper, axes[0:3])
    elbow = np.stack([axes[3], dropped[0], axes[4]])
    out[..., 3], _, out[..., 4] = three_axis_angles(_conj_mul(q_upper, q_fore), elbow)
    wrist = np.stack([axes[5], axes[6], dropped[1]])
    out[..., 5], out[..., 6], _ = three_axis_angles(_conj_mul(q_fore, q_hand), wrist)
    return out


def segment_orientations_from_angles(
    model: ArmModel, angles: npt.ArrayLike
) -> dict[str, FloatArray]:
    """Segment orientations (N, 4) x, y, z, w in arm_base from joint angles (N, 7) in rad.

    The rotation part of the product of exponentials: R_upper = Π₁..₃ exp(ω̂ᵢθᵢ),
    R_forearm = R_upper Π₄..₅, R_hand = R_forearm Π₆..₇ (paper eq. (9), Rodrigues eq. (10) in
    quaternion form).
    """
    theta = np.asarray(angles, dtype=np.float64)
    if theta.shape[-1:] != (len(JOINT_NAMES),):
        raise ValueError(
            f'joint angles: expected shape (N, {len(JOINT_NAMES)}) in JOINT_NAMES '
            f'order, got {theta.shape}'
        )
    axes = model.joint_axes
    q = [quat.from_axis_angle(axes[j], theta[..., j]) for j in range(len(JOINT_NAMES))]
    upper = quat.multiply(quat.multiply(q[0], q[1]), q[2])
    fore = quat.multiply(upper, quat.multiply(q[3], q[4]))
    hand = quat.multiply(fore, quat.multiply(q[5], q[6]))
    return {'upper_arm': upper, 'forearm': fore, 'hand': hand}
