"""simulated_devices node over DDS: devices reachable at the configured links, diagnostics."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter

from arm_tracking.nodes._params import ParameterError
from arm_tracking.nodes.simulated_devices import SimulatedDevicesNode

pytestmark = pytest.mark.ros


def _params(link_dir: Path, **extra: object) -> list[Parameter]:
    values = {
        'link_dir': str(link_dir),
        'natnet_command_port': 0,
        'natnet_data_port': 0,
        'duration_s': 10.0,
        'imu_rate_hz': 50.0,
        **extra,
    }
    return [Parameter(k, value=v) for k, v in values.items()]


def test_devices_come_up_at_the_links_and_report_diagnostics(ros, tmp_path: Path) -> None:
    node = SimulatedDevicesNode(context=ros.context, parameter_overrides=_params(tmp_path))
    try:
        ros.add(node)
        for segment in ('upper_arm', 'forearm', 'hand'):
            assert os.path.realpath(tmp_path / segment).startswith('/dev/pts/')
        diagnostics = ros.collect(DiagnosticArray, '/diagnostics', 10)
        msgs = diagnostics.wait_for(
            1,
            timeout_s=5.0,
            predicate=lambda m: any(s.name == 'simulated_devices: devices' for s in m.status),
        )
        status = next(s for s in msgs[0].status if s.name == 'simulated_devices: devices')
        keys = {kv.key for kv in status.values}
        assert {'upper_arm_dropped', 'hand_samples', 'optitrack_frames'} <= keys
    finally:
        node.close()
    assert not (tmp_path / 'hand').exists()


def test_out_of_range_rate_is_refused(ros, tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match='imu_rate_hz'):
        SimulatedDevicesNode(
            context=ros.context, parameter_overrides=_params(tmp_path, imu_rate_hz=1000.0)
        )
