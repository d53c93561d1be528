"""A simulated session served in real time: ``source(t_s)`` callables for the simulated devices.

``SimulatedXsens`` and ``SimulatedMotive`` call their source with *device* time (seconds since
that device powered up / started streaming). All devices of one demo share a ``SessionClock``;
each source anchors its device's time onto the monotonic clock at its first call, so every
device reports the same physical motion at the same wall time whatever order they started in.
Before the clock's ``start()`` (and at any negative session time) the arm holds the N-pose of
t = 0, so a demo can bring its drivers up first and then start the motion.

Samples are produced a block at a time (``BLOCK_S`` seconds, vectorised) and cached, so a source
call costs a dictionary lookup, not a kinematics evaluation; memory stays bounded for any
session length (two blocks per stream).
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


class _AnchoredBlocks(Generic[BlockT]):
    """Maps device time to a sample index on the session grid and caches sample blocks."""

    def __init__(
        self, clock: SessionClock, rate_hz: float, make_block: Callable[[int, int], BlockT]
    ) -> None:
        self._clock = clock
        self.rate_hz = rate_hz
        self._block_n = max(1, round(BLOCK_S * rate_hz))
        self._make_block = make_block
        self._device_zero_monotonic_s: float | None = None
        self._blocks: OrderedDict[int, BlockT] = OrderedDict()
        self._lock = threading.Lock()
        self.calls = 0  # samples served (the device asked for one per sample it emitted)

    def reanchor(self) -> None:
        """The device restarted its clock (replug / restart): anchor again at the next call."""
        self._device_zero_monotonic_s = None

    def locate(self, device_time_s: float) -> tuple[BlockT, int]:
        with self._lock:
            self.calls += 1
            if self._device_zero_monotonic_s is None:
                self._device_zero_monotonic_s = time.monotonic() - device_time_s
            t = self._clock.session_time_s(device_time_s + self._device_zero_monotonic_s)
            k = max(0, round(t * self.rate_hz))
            b = k // self._block_n
            block = self._blocks.get(b)
            if block is None:
                block = self._make_block(b * self._block_n, self._block_n)
                self._blocks[b] = block
                while len(self._blocks) > _KEPT_BLOCKS:
                    self._blocks.popitem(last=False)
            return block, k - b * self._block_n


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

    def reanchor(self) -> None:
        self._blocks.reanchor()

    @property
    def samples_served(self) -> int:
        return self._blocks.calls

    def __call__(self, t_s: float) -> ImuReading:
        block, i = self._blocks.locate(t_s)
        mag = None if block.magnetic_field_t is None else block.magnetic_field_t[i].copy()
        return ImuReading(
            orientation_xyzw=block.orientation_xyzw[i].copy(),
            acceleration_m_s2=block.linear_acceleration_m_s2[i].copy(),
            rate_of_turn_rad_s=block.angular_velocity_rad_s[i].copy(),
            magnetic_field_tesla=mag,
        )


class LiveMotiveSource:
    """``source(t_s) -> list[RigidBodyState]`` in Motive's own (Y-up) frame, metres."""

    def __init__(self, session: Session, clock: SessionClock) -> None:
        self._blocks: _AnchoredBlocks[OptiTrackSamples] = _AnchoredBlocks(
            clock, session.optitrack.config.rate_hz, session.optitrack_samples
        )
        self.valid_frames: dict[str, int] = {}  # per rigid body: frames it was tracked in

    def reanchor(self) -> None:
        self._blocks.reanchor()

    @property
    def frames_served(self) -> int:
        return self._blocks.calls

    def __call__(self, t_s: float) -> list[RigidBodyState]:
        block, i = self._blocks.locate(t_s)
        states = []
        for track in block.bodies.values():
            valid = bool(track.tracking_valid[i])
            self.valid_frames[track.name] = self.valid_frames.get(track.name, 0) + int(valid)
            states.append(
                RigidBodyState(
                    id=track.id,
                    name=track.name,
                    position_m=np.asarray(track.position_m[i], dtype=np.float64),
                    orientation_xyzw=np.asarray(track.orientation_xyzw[i], dtype=np.float64),
                    tracking_valid=valid,
                    markers_m=np.asarray(track.markers_m[i], dtype=np.float64) if valid else None,
                )
            )
        return states
