"""Rigid-body geometry: quaternions (x, y, z, w), SO(3), SE(3) and twists (pure numpy).

Every function is vectorised over leading dimensions: a quaternion array has shape (..., 4),
a rotation matrix (..., 3, 3), a homogeneous transform (..., 4, 4), a twist (..., 6) ordered
(v, ω) as in the paper's eq. (6) and Murray, Li, Sastry (1994) ch. 2.
"""

from arm_tracking.geometry.quaternion import QuaternionError

__all__ = ['QuaternionError']
