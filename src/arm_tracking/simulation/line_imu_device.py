"""A simulated home-made Bluetooth IMU on a pseudo-terminal: text lines at 60 Hz.

Lines follow :mod:`arm_tracking.imu.line_protocol` in the given :class:`LineFormat`. For tests
it can damage lines on purpose: ``malformed_rate`` (a line loses a field) and
``bad_checksum_rate`` (a wrong ``*HH``); damaged lines are recorded as not intact.
"""

from __future__ import annotations

import random

from arm_tracking.imu.line_protocol import LineFormat, format_line
from arm_tracking.simulation.imu_reading import ImuReading
from arm_tracking.simulation.serial_device import ImuSource, SimulatedSerialDevice

__all__ = ['ImuReading', 'SimulatedLineImu']


class SimulatedLineImu(SimulatedSerialDevice):
    """``SimulatedLineImu(source, rate_hz=60.0)``; ``.port`` is the path the driver opens."""

    def __init__(
        self,
        source: ImuSource | None = None,
        rate_hz: float = 60.0,
        *,
        line_format: LineFormat | None = None,
        with_checksum: bool = True,
        malformed_rate: float = 0.0,
        bad_checksum_rate: float = 0.0,
        clock_drift_ppm: float = 0.0,
        seed: int = 0,
    ) -> None:
        super().__init__(
            source, rate_hz, name='rfcommSIM', clock_drift_ppm=clock_drift_ppm, seed=seed
        )
        self.line_format = line_format if line_format is not None else LineFormat()
        self.with_checksum = with_checksum
        self.malformed_rate = malformed_rate
        self.bad_checksum_rate = bad_checksum_rate
        self._damage_rng = random.Random(seed + 1)
        self.damaged: set[int] = set()  # sequence numbers of lines damaged on purpose

    def encode_sample(self, sequence: int, device_time_s: float) -> tuple[bytes, int] | None:
        reading = self.source(device_time_s)
        q = reading.orientation_xyzw
        a = reading.acceleration_m_s2
        g = reading.rate_of_turn_rad_s
        values = {
            't': device_time_s,
            'seq': float(sequence),
            'ax': float(a[0]), 'ay': float(a[1]), 'az': float(a[2]),
            'gx': float(g[0]), 'gy': float(g[1]), 'gz': float(g[2]),
            'qx': float(q[0]), 'qy': float(q[1]), 'qz': float(q[2]), 'qw': float(q[3]),
        }  # fmt: skip
        m = reading.magnetic_field_tesla
        if m is not None:
            values.update(mx=float(m[0]), my=float(m[1]), mz=float(m[2]))
        line = format_line(self.line_format, values, self.with_checksum)
        roll = self._damage_rng.random()
        if roll < self.malformed_rate:
            text = line.decode('ascii')
            line = (text[: text.rfind(',')] + '\r\n').encode('ascii')  # lose the last field
            self.damaged.add(sequence)
        elif roll < self.malformed_rate + self.bad_checksum_rate and self.with_checksum:
            star = line.rfind(b'*')
            wrong = (int(line[star + 1 : star + 3], 16) ^ 0x5A) & 0xFF
            line = line[: star + 1] + f'{wrong:02X}'.encode('ascii') + b'\r\n'
            self.damaged.add(sequence)
        return line, sequence
