"""The protocol-independent sample every IMU parser produces and the driver node publishes."""

from __future__ import annotations

from dataclasses import dataclass

Vector3 = tuple[float, float, float]
QuaternionXyzw = tuple[float, float, float, float]


@dataclass(slots=True)
class ImuSample:
    """One measurement instant in REP 103 units: rad/s, m/s^2, tesla, orientation x, y, z, w
    of the sensor frame in ENU. A field is None when the device did not send it."""

    device_time_s: float | None = None  # device sample clock, continuous (wraps undone)
    orientation_xyzw: QuaternionXyzw | None = None
    angular_velocity_rad_s: Vector3 | None = None
    linear_acceleration_m_s2: Vector3 | None = None
    magnetic_field_tesla: Vector3 | None = None
    sequence: int | None = None  # packet counter as sent (for gap counting)
    status: int | None = None  # device status word (Xsens layout, see xbus_ids.StatusFlag)
