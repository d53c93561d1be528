"""Per-sample-set arm tracking for the live node: calibration, joint angles, joint positions and
the TF chain of one time-aligned set of sensor orientations, in plain floats (see ``_scalar``).

The same results as :meth:`Calibration.segment_orientations`, :func:`joint_angles` and
:func:`joint_positions` on one sample (the tests hold them equal).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from arm_tracking.kinematics import _scalar as sc
from arm_tracking.kinematics.angles import GIMBAL_COS
from arm_tracking.kinematics.calibration import TORSO, Calibration
from arm_tracking.kinematics.model import JOINTS, POSITION_KEYS, SEGMENTS, ArmModel
from arm_tracking.kinematics.positions import MODES

#: TF frames published by the node, parent → child, and the segment each child frame moves with.
TF_CHAIN: tuple[tuple[str, str, str], ...] = (
    ('arm_base', 'shoulder', 'upper_arm'),
    ('shoulder', 'elbow', 'forearm'),
    ('elbow', 'wrist', 'hand'),
    ('wrist', 'hand_tip', 'hand'),
)
#: The segment whose orientation each joint pose carries (the segment distal to the joint).
JOINT_SEGMENT: dict[str, str] = {'shoulder': 'upper_arm', 'elbow': 'forearm', 'wrist': 'hand'}


@dataclass(frozen=True)
class Link:
    """One TF transform: the child frame in the parent frame."""

    parent: str
    child: str
    translation_m: sc.Vec
    rotation_xyzw: sc.Quat


@dataclass(frozen=True)
class ArmState:
    """The tracked arm at one instant: everything the node publishes, in arm_base."""

    segment_orientations: dict[str, sc.Quat]  # as used for positions (projected if constrained)
    joint_angles_rad: tuple[float, ...]  # JOINT_NAMES order
    positions_m: dict[str, sc.Vec]  # POSITION_KEYS
    links: tuple[Link, ...]  # TF_CHAIN order


def unit_orientation(q: Sequence[float]) -> sc.Quat | None:
    """``q`` (x, y, z, w) normalised, or None when it cannot be a rotation (zero, NaN, inf)."""
    try:
        return sc.normalize(q, 'orientation')
    except (ValueError, TypeError):
        return None


def valid_orientation(q: Sequence[float]) -> bool:
    """Whether ``q`` (x, y, z, w) can be a rotation: finite and not (near) zero."""
    return unit_orientation(q) is not None


class ArmTracker:
    """Turns one set of sensor orientations (x, y, z, w per segment) into an :class:`ArmState`."""

    def __init__(
        self, model: ArmModel, calibration: Calibration | None = None, mode: str = 'direct'
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode {mode!r} is invalid, expected 'direct' or 'constrained'")
        self.model = model
        self.mode = mode
        axes = [tuple(float(c) for c in a) for a in model.joint_axes]
        dropped = [tuple(float(c) for c in a) for a in model.dropped_axes]
        self._axes: list[sc.Vec] = [(a[0], a[1], a[2]) for a in axes]
        d = [(a[0], a[1], a[2]) for a in dropped]
        self._shoulder = (self._axes[0], self._axes[1], self._axes[2])
        self._elbow = (self._axes[3], d[0], self._axes[4])
        self._wrist = (self._axes[5], self._axes[6], d[1])
        self._dets = tuple(
            float(np.linalg.det(np.array(s).T)) for s in (self._shoulder, self._elbow, self._wrist)
        )
        self._lengths = model.segment_lengths_m
        self.calibration = calibration if calibration is not None else Calibration.identity()

    @property
    def calibration(self) -> Calibration:
        return self._calibration

    @calibration.setter
    def calibration(self, calibration: Calibration) -> None:
        self._calibration = calibration
        corrections: dict[str, tuple[sc.Quat, sc.Quat]] = {}
        for name, c in calibration.segments.items():
            h = sc.normalize(c.heading.tolist(), f'{name} heading')
            m = sc.normalize(c.mounting.tolist(), f'{name} mounting')
            corrections[name] = (sc.conj(h), sc.conj(m))
        self._corrections = corrections
        self.needed_segments: tuple[str, ...] = (
            (*SEGMENTS, TORSO) if calibration.has_torso else SEGMENTS
        )

    def segment_orientations(
        self, sensor: Mapping[str, Sequence[float]], normalized: bool = False
    ) -> dict[str, sc.Quat]:
        """Segment orientations in arm_base (Calibration.segment_orientations on one sample).

        ``normalized``: the caller already passed every orientation through
        :func:`unit_orientation` (the node does, on arrival), so it is not normalised again.
        """
        out: dict[str, sc.Quat] = {}
        for name in self.needed_segments:
            raw = sensor[name]
            q: sc.Quat = (
                (raw[0], raw[1], raw[2], raw[3])
                if normalized
                else sc.normalize(raw, f'sensor orientation {name!r}')
            )
            corr = self._corrections.get(name)
            out[name] = q if corr is None else sc.mul(sc.mul(corr[0], q), corr[1])
        if TORSO in out:
            torso_inv = sc.conj(out.pop(TORSO))
            out = {s: sc.mul(torso_inv, q) for s, q in out.items()}
        return out

    def joint_angles(self, seg: Mapping[str, sc.Quat]) -> tuple[float, ...]:
        """The 7 joint angles (joint_angles on one sample)."""
        up, fo, ha = seg['upper_arm'], seg['forearm'], seg['hand']
        s = sc.three_axis_angles(up, self._shoulder, self._dets[0], GIMBAL_COS)
        e = sc.three_axis_angles(sc.mul(sc.conj(up), fo), self._elbow, self._dets[1], GIMBAL_COS)
        w = sc.three_axis_angles(sc.mul(sc.conj(fo), ha), self._wrist, self._dets[2], GIMBAL_COS)
        return (s[0], s[1], s[2], e[0], e[2], w[0], w[1])

    def orientations_from_angles(self, theta: Sequence[float]) -> dict[str, sc.Quat]:
        """segment_orientations_from_angles on one sample."""
        q = [sc.axis_angle(a, t) for a, t in zip(self._axes, theta, strict=True)]
        up = sc.mul(sc.mul(q[0], q[1]), q[2])
        fo = sc.mul(up, sc.mul(q[3], q[4]))
        return {'upper_arm': up, 'forearm': fo, 'hand': sc.mul(fo, sc.mul(q[5], q[6]))}

    def process(self, sensor: Mapping[str, Sequence[float]], normalized: bool = False) -> ArmState:
        """Calibrate, decompose and chain one sample set. ValueError on a bad quaternion."""
        seg = self.segment_orientations(sensor, normalized)
        theta = self.joint_angles(seg)
        if self.mode == 'constrained':
            seg = self.orientations_from_angles(theta)
        lu, lf, lh = self._lengths
        elbow = sc.down_vector(seg['upper_arm'], lu)
        wrist = sc.add(elbow, sc.down_vector(seg['forearm'], lf))
        tip = sc.add(wrist, sc.down_vector(seg['hand'], lh))
        positions = dict(zip(POSITION_KEYS, ((0.0, 0.0, 0.0), elbow, wrist, tip), strict=True))
        up, fo, ha = seg['upper_arm'], seg['forearm'], seg['hand']
        links = (
            Link('arm_base', 'shoulder', (0.0, 0.0, 0.0), up),
            Link('shoulder', 'elbow', (0.0, 0.0, -lu), sc.mul(sc.conj(up), fo)),
            Link('elbow', 'wrist', (0.0, 0.0, -lf), sc.mul(sc.conj(fo), ha)),
            Link('wrist', 'hand_tip', (0.0, 0.0, -lh), sc.IDENTITY),
        )
        return ArmState(seg, theta, positions, links)


__all__ = [
    'JOINTS',
    'JOINT_SEGMENT',
    'TF_CHAIN',
    'ArmState',
    'ArmTracker',
    'Link',
    'valid_orientation',
]
