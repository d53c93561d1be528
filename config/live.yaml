# Parameters for `ros2 launch arm_tracking live.launch.py`. Each node declares every parameter
# here with a description and valid range (`ros2 param describe <node> <name>`).
# Units are in the parameter names or their descriptions.

# --- imu_driver (one per segment, namespaces upper_arm, forearm, hand) ---
/**/imu_driver:
  ros__parameters: {}

# --- arm_kinematics ---
/**/arm_kinematics:
  ros__parameters: {}

# --- natnet_bridge ---
/**/natnet_bridge:
  ros__parameters: {}

# --- evaluator ---
/**/evaluator:
  ros__parameters: {}
