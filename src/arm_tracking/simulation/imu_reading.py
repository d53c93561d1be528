"""What a simulated IMU measures at one instant (the input of every simulated IMU device)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass
class ImuReading:
    """One sample in the IMU's own conventions (REP 103 / 145).

    orientation_xyzw: sensor orientation in its world frame (ENU), x, y, z, w.
    acceleration_m_s2: specific force in the sensor frame (gravity included, +9.81 up at rest).
    rate_of_turn_rad_s: angular rate in the sensor frame.
    magnetic_field_tesla: magnetic field in the sensor frame, or None when not measured.
    """

    orientation_xyzw: NDArray[np.float64]
    acceleration_m_s2: NDArray[np.float64]
    rate_of_turn_rad_s: NDArray[np.float64]
    magnetic_field_tesla: NDArray[np.float64] | None = None


def still_reading(_t_s: float = 0.0) -> ImuReading:
    """A sensor lying still and level, facing east: a default ``source`` for devices."""
    return ImuReading(
        np.array([0.0, 0.0, 0.0, 1.0]),
        np.array([0.0, 0.0, 9.81]),
        np.zeros(3),
        np.array([0.0, 20e-6, -40e-6]),
    )
