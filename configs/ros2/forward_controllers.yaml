# ros2_control controllers for `teleglove bridge --ros2 rmw-zenoh --ros2-controller forward`, robot `paper`: the
# usual choice for teleoperation with a position-streaming controller. The bridge sends every control period
# (1 kHz) a std_msgs/msg/Float64MultiArray of positions (rad), in the order of `joints`, to
# `/forward_position_controller/commands` (arm) and `/hand_forward_position_controller/commands` (hand). The
# positions are already jerk-limited and inside the joint limits; forward_command_controller
# (position_controllers/JointGroupPositionController) writes them to the `position` command interface as they
# come. tests/e2e/ros2.rs checks the joint lists against the bridge's own.
controller_manager:
  ros__parameters:
    update_rate: 1000
    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    forward_position_controller:
      type: position_controllers/JointGroupPositionController
    hand_forward_position_controller:
      type: position_controllers/JointGroupPositionController

forward_position_controller:
  ros__parameters:
    joints: [alpha_a, beta_a, gamma_a, gamma_b, alpha_c, beta_c, gamma_c]

hand_forward_position_controller:
  ros__parameters:
    joints: [thumb_cmc, thumb_mcp, thumb_ip, index_mcp, index_pip, index_dip, middle_mcp, middle_pip, middle_dip, ring_mcp, ring_pip, ring_dip, little_mcp, little_pip, little_dip]
