# Parameters for `ros2 launch arm_tracking demo.launch.py` (simulated hardware, no setup).
# The same values drive `arm-tracking demo` (one process); see README. Rates: IMUs at 100 Hz and
# OptiTrack at 120 Hz keep the whole system comfortably real-time on a 2-core machine.

/**/simulated_devices:
  ros__parameters:
    duration_s: 600.0        # the simulated arm moves this long, then holds still
    seed: 0
    speed: mixed
    imu_rate_hz: 100.0
    magnetometer: true
    soft_tissue: false
    optitrack_rate_hz: 120.0
    link_dir: /tmp/arm_tracking_demo   # IMU ports: /tmp/arm_tracking_demo/<segment>
    natnet_multicast: false
    natnet_server_address: 127.0.0.1
    natnet_command_port: 1510
    natnet_data_port: 1511
    natnet_version: '3.0'

/**/arm_kinematics:
  ros__parameters:
    calibrate_on_start: true     # the simulated session starts with a 3-s still N-pose
    sync_tolerance_s: 0.006      # 100 Hz devices with independent phases: half a period + 1 ms

/**/natnet_bridge:
  ros__parameters:
    server_address: 127.0.0.1
    connection_type: unicast
    command_port: 1510
    data_port: 1511
    up_axis: y
