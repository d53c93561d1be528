# Parameters for `ros2 launch arm_tracking live.launch.py`. Each node declares every parameter
# here with a description and valid range (`ros2 param describe <node> <name>`).
# Units are in the parameter names or their descriptions.

# --- imu_driver (one per segment, namespaces upper_arm, forearm, hand) ---
/**/imu_driver:
  ros__parameters: {}

# --- arm_kinematics ---
/**/arm_kinematics:
  ros__parameters:
    upper_arm_length_m: 0.30        # shoulder to elbow centre, measured on the subject
    forearm_length_m: 0.25          # elbow to wrist centre
    hand_length_m: 0.08             # wrist centre to hand tip
    side: right                     # right | left (mirrors the model)
    mode: direct                    # direct | constrained (3/2/2 DoF projection, PoE)
    use_torso: false                # true: also /torso/imu/data, torso rotation removed
    # Sensor frame in the segment frame, x, y, z, w (identity: sensor axes = segment axes).
    mounting_upper_arm_xyzw: [0.0, 0.0, 0.0, 1.0]
    mounting_forearm_xyzw: [0.0, 0.0, 0.0, 1.0]
    mounting_hand_xyzw: [0.0, 0.0, 0.0, 1.0]
    mounting_torso_xyzw: [0.0, 0.0, 0.0, 1.0]
    sync_tolerance_s: 0.005         # never combine samples further apart than this
    calibration_window_s: 2.0       # N-pose recording time after ~/calibrate
    calibration_max_rate_rad_s: 0.2
    calibration_timeout_s: 5.0
    calibrate_on_start: false
    marker_rate_hz: 30.0
    diagnostics_period_s: 1.0

# --- natnet_bridge ---
/**/natnet_bridge:
  ros__parameters:
    server_address: 127.0.0.1        # Motive host (IPv4)
    local_interface: 0.0.0.0         # local interface joining the multicast group (0.0.0.0: by route)
    multicast_group: 239.255.42.99   # Motive streaming pane: Multicast Interface
    command_port: 1510
    data_port: 1511
    connection_type: multicast       # multicast | unicast (Motive: Transmission Type)
    up_axis: y                       # what Motive streams; y is converted to Z-up (REP 103)
    frame_id: optitrack
    rigid_bodies: ''                 # 'motive_name[:published_name], ...'; empty: all bodies
    publish_markers: true
    publish_tf: true
    silence_timeout_s: 0.5           # no frame this long: handshake again
    keepalive_period_s: 1.0          # unicast keep-alive
    echo_period_s: 1.0               # clock-sync echo requests
    diagnostics_period_s: 1.0

# --- evaluator ---
/**/evaluator:
  ros__parameters:
    joints: [shoulder, elbow, wrist]
    estimate_topic_pattern: /arm/{joint}/pose
    reference_topic_pattern: /optitrack/rigid_bodies/{joint}/pose   # or another rigid body
    spatial_method: umeyama        # three-point | umeyama | umeyama-se3
    temporal_method: none          # none (shared ROS clock) | xcorr | paper
    max_offset_s: 0.5
    warmup_s: 5.0                  # data on both sides before the first estimate
    window_s: 60.0                 # refit on the newest 60 s (0 = everything buffered)
    refit_period_s: 1.0
    publish_period_s: 0.05
    gap_limit_s: 0.1               # never interpolate across longer gaps
    max_buffer_s: 3600.0           # data kept for ~/save
    output_dir: evaluation_results # written by ~/save and on shutdown
    save_on_shutdown: true
    plots: true
    frame_id: optitrack
    child_frame_id: arm_base
    diagnostics_period_s: 1.0
