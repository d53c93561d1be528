# Parameters for `ros2 launch arm_tracking replay.launch.py bag:=...` (use_sim_time is set by the
# launch file). Change segment lengths, mode or mountings here to re-evaluate a session.

/**/arm_kinematics:
  ros__parameters:
    upper_arm_length_m: 0.30
    forearm_length_m: 0.25
    hand_length_m: 0.08
    mode: direct
    calibrate_on_start: true     # N-pose from the first calibration_window_s of the bag
    calibration_window_s: 2.0
