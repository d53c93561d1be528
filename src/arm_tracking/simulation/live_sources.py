"""A simulated session served in real time: ``source(t_s)`` callables for the simulated devices.

``SimulatedXsens`` and ``SimulatedMotive`` call their source with *device* time (seconds since
that device powered up / started streaming). All devices of one demo share a ``SessionClock``.
A device tells its source where its time zero lies on the monotonic clock (``reanchor``, at
power-up / start), so every device reports the same physical motion at the same wall time
whatever order they started in, and however late a busy machine runs their threads: a sample
shows the motion at the instant its device time stands for, not when it happened to be
computed. (A device that never says is anchored at its first call, which is late by however
long that call was.) Before the clock's ``start()`` (and at any negative session time) the arm
holds the N-pose of t = 0, so a demo can bring its drivers up first and then start the motion.

Samples are produced a block at a time (``BLOCK_S`` seconds on the session's grid, vectorised)
and cached, so a source call costs a dictionary lookup, not a kinematics evaluation; a device
whose sample instants fall between grid points gets the two neighbours interpolated (linear;
normalised linear for quaternions, exact enough over one grid step), so no device sees the
motion up to half a grid step early or late. Memory stays bounded for any session length (two
blocks per stream).
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, TypeVar

import numpy as np

from arm_tracking.simulation.imu_model import ImuSamples
from arm_tracking.simulation.imu_reading import ImuReading
from arm_tracking.simulation.motive_server import RigidBodyState
from arm_tracking.simulation.optitrack_model import OptiTrackSamples
from arm_tracking.simulation.session import Session

BLOCK_S = 1.0
_KEPT_BLOCKS = 2

BlockT = TypeVar('BlockT')


class SessionClock:
    """Physical session time: seconds since ``start()`` on the monotonic clock (the motion
    starts then; ``start()`` may be called again to restart it)."""

    def __init__(self) -> None:
        self.start_monotonic_s = time.monotonic()

    def start(self) -> None:
        self.start_monotonic_s = time.monotonic()

    def now_s(self) -> float:
        return time.monotonic() - self.start_monotonic_s

    def session_time_s(self, monotonic_s: float) -> float:
        return monotonic_s - self.start_monotonic_s


def _nlerp(q0: np.ndarray, q1: np.ndarray, fraction: float) -> np.ndarray:
    """Normalised linear interpolation of unit quaternions (the short way round)."""
    if float(np.dot(q0, q1)) < 0.0:
        q1 = -q1
    q = (1.0 - fraction) * q0 + fraction * q1
    return np.asarray(q / np.linalg.norm(q), dtype=np.float64)


def _lerp(a: np.ndarray, b: np.ndarray, fraction: float) -> np.ndarray:
    return np.asarray((1.0 - fraction) * a + fraction * b, dtype=np.float64)


class _AnchoredBlocks(Generic[BlockT]):
    """Maps device time to a (fractional) sample index on the session grid and caches sample
    blocks."""

    def __init__(
        self, clock: SessionClock, rate_hz: float, make_block: Callable[[int, int], BlockT]
    ) -> None:
        self._clock = clock
        self.rate_hz = rate_hz
        self._block_n = max(1, round(BLOCK_S * rate_hz))
        self._make_block = make_block
        self._device_zero_monotonic_s: float | None = None
        self._host_s_per_device_s = 1.0
        self._blocks: OrderedDict[int, BlockT] = OrderedDict()
        self._lock = threading.Lock()
        self.calls = 0  # samples served (the device asked for one per sample it emitted)

    def reanchor(
        self, device_zero_monotonic_s: float | None = None, host_s_per_device_s: float = 1.0
    ) -> None:
        """The device (re)started its clock: its time zero is at ``device_zero_monotonic_s`` on
        the monotonic clock and it runs ``host_s_per_device_s`` host seconds per device second
        (its drift); ``None``: anchor at the next call instead."""
        with self._lock:
            self._device_zero_monotonic_s = device_zero_monotonic_s
            self._host_s_per_device_s = host_s_per_device_s

    def _row(self, k: int) -> tuple[BlockT, int]:
        b = k // self._block_n
        block = self._blocks.get(b)
        if block is None:
            block = self._make_block(b * self._block_n, self._block_n)
            self._blocks[b] = block
            while len(self._blocks) > _KEPT_BLOCKS + 1:  # + 1: a pair may straddle two blocks
                self._blocks.popitem(last=False)
        return block, k - b * self._block_n

    def locate(self, device_time_s: float) -> tuple[tuple[BlockT, int], tuple[BlockT, int], float]:
        """The grid samples before and after the device time and the fraction between them."""
        with self._lock:
            self.calls += 1
            if self._device_zero_monotonic_s is None:
                self._device_zero_monotonic_s = time.monotonic() - device_time_s
            monotonic_s = self._device_zero_monotonic_s + device_time_s * self._host_s_per_device_s
            x = max(0.0, self._clock.session_time_s(monotonic_s) * self.rate_hz)
            k = int(x)
            return self._row(k), self._row(k + 1), x - k


class LiveImuSource:
    """``source(t_s) -> ImuReading`` for one segment's simulated IMU (session IMU rate)."""

    def __init__(self, session: Session, segment: str, clock: SessionClock) -> None:
        if segment not in session.imus:
            raise ValueError(f'session has no IMU on {segment!r} (has {sorted(session.imus)})')
        self.segment = segment
        self._blocks: _AnchoredBlocks[ImuSamples] = _AnchoredBlocks(
            clock,
            session.config.imu_rate_hz,
            lambda first, n: session.imu_samples(segment, first, n),
        )

    def reanchor(
        self, device_zero_monotonic_s: float | None = None, host_s_per_device_s: float = 1.0
    ) -> None:
        self._blocks.reanchor(device_zero_monotonic_s, host_s_per_device_s)

    @property
    def samples_served(self) -> int:
        return self._blocks.calls

    def __call__(self, t_s: float) -> ImuReading:
        (a, i), (b, j), f = self._blocks.locate(t_s)
        mag = None
        if a.magnetic_field_t is not None and b.magnetic_field_t is not None:
            mag = _lerp(a.magnetic_field_t[i], b.magnetic_field_t[j], f)
        return ImuReading(
            orientation_xyzw=_nlerp(a.orientation_xyzw[i], b.orientation_xyzw[j], f),
            acceleration_m_s2=_lerp(
                a.linear_acceleration_m_s2[i], b.linear_acceleration_m_s2[j], f
            ),
            rate_of_turn_rad_s=_lerp(a.angular_velocity_rad_s[i], b.angular_velocity_rad_s[j], f),
            magnetic_field_tesla=mag,
        )


class LiveMotiveSource:
    """``source(t_s) -> list[RigidBodyState]`` in Motive's own (Y-up) frame, metres."""

    def __init__(self, session: Session, clock: SessionClock) -> None:
        self._blocks: _AnchoredBlocks[OptiTrackSamples] = _AnchoredBlocks(
            clock, session.optitrack.config.rate_hz, session.optitrack_samples
        )
        self.valid_frames: dict[str, int] = {}  # per rigid body: frames it was tracked in

    def reanchor(
        self, device_zero_monotonic_s: float | None = None, host_s_per_device_s: float = 1.0
    ) -> None:
        self._blocks.reanchor(device_zero_monotonic_s, host_s_per_device_s)

    @property
    def frames_served(self) -> int:
        return self._blocks.calls

    def __call__(self, t_s: float) -> list[RigidBodyState]:
        (a, i), (b, j), f = self._blocks.locate(t_s)
        states = []
        for name, track in a.bodies.items():
            after = b.bodies[name]
            valid = bool(track.tracking_valid[i]) and bool(after.tracking_valid[j])
            self.valid_frames[track.name] = self.valid_frames.get(track.name, 0) + int(valid)
            states.append(
                RigidBodyState(
                    id=track.id,
                    name=track.name,
                    position_m=_lerp(track.position_m[i], after.position_m[j], f),
                    orientation_xyzw=_nlerp(
                        track.orientation_xyzw[i], after.orientation_xyzw[j], f
                    ),
                    tracking_valid=valid,
                    markers_m=_lerp(track.markers_m[i], after.markers_m[j], f) if valid else None,
                )
            )
        return states
