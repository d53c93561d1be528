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
  ros__parameters: {}

# --- evaluator ---
/**/evaluator:
  ros__parameters: {}
