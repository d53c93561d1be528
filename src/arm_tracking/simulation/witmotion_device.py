"""A simulated WitMotion Bluetooth IMU (WT901 family) on a pseudo-terminal.

Streams one 0x50 time, 0x51 acceleration, 0x52 angular rate, 0x53 angle and 0x59 quaternion
frame group per sample (:mod:`arm_tracking.imu.witmotion`), optionally with byte corruption.
"""

from __future__ import annotations

from arm_tracking.imu.witmotion import encode_sample
from arm_tracking.simulation.imu_reading import ImuReading
from arm_tracking.simulation.serial_device import ImuSource, SimulatedSerialDevice

__all__ = ['ImuReading', 'SimulatedWitMotion']


class SimulatedWitMotion(SimulatedSerialDevice):
    """``SimulatedWitMotion(source, rate_hz=50.0)``; ``.port`` is the path the driver opens."""

    def __init__(
        self,
        source: ImuSource | None = None,
        rate_hz: float = 50.0,
        *,
        with_time: bool = True,
        corruption_rate: float = 0.0,
        clock_drift_ppm: float = 0.0,
        seed: int = 0,
    ) -> None:
        super().__init__(
            source,
            rate_hz,
            name='rfcommWIT',
            corruption_rate=corruption_rate,
            clock_drift_ppm=clock_drift_ppm,
            seed=seed,
        )
        self.with_time = with_time

    def encode_sample(self, sequence: int, device_time_s: float) -> tuple[bytes, int] | None:
        reading = self.source(device_time_s)
        data = encode_sample(
            [float(v) for v in reading.acceleration_m_s2],
            [float(v) for v in reading.rate_of_turn_rad_s],
            [float(v) for v in reading.orientation_xyzw],
            device_time_s if self.with_time else None,
        )
        return data, sequence
