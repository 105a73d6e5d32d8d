# ros2_control controllers for `teleglove bridge --ros2 rmw-zenoh --ros2-controller trajectory` (the default),
# robot `paper` (the paper's arm and its five-finger hand). For another robot, put its joint names (the bridge
# answers them on `teleglove/<robot>/<arm>/config`) in `joints`; tests/e2e/ros2.rs checks these lists against the
# bridge's own.
#
# The bridge sends each controller, 100 times a second (`--ros2-rate`), a JointTrajectory with a zero stamp (start
# on receipt) holding the next 50 ms of its planned jerk-limited trajectory as 10 points every 5 ms, each with
# positions, velocities and accelerations. The options this relies on (joint_trajectory_controller, Jazzy):
# - `allow_nonzero_velocity_at_trajectory_end: true`: a horizon's last point is in motion; from Jazzy on the
#   controller refuses such a trajectory by default (ros2_controllers PR #834).
# - `allow_partial_joints_goal: false`: every message names all of the controller's joints, arm and hand apart.
# - `interpolation_method: splines`: the points carry velocities and accelerations, so the controller's splines
#   follow the planned motion between them.
# - `constraints.goal_time: 0.0`: no goal-time check on a stream that is replaced every 10 ms.
controller_manager:
  ros__parameters:
    update_rate: 1000
    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    arm_controller:
      type: joint_trajectory_controller/JointTrajectoryController
    hand_controller:
      type: joint_trajectory_controller/JointTrajectoryController

arm_controller:
  ros__parameters:
    joints: [alpha_a, beta_a, gamma_a, gamma_b, alpha_c, beta_c, gamma_c]
    command_interfaces: [position]
    state_interfaces: [position, velocity]
    allow_nonzero_velocity_at_trajectory_end: true
    allow_partial_joints_goal: false
    interpolation_method: splines
    constraints:
      goal_time: 0.0
      stopped_velocity_tolerance: 0.01

hand_controller:
  ros__parameters:
    joints: [thumb_cmc, thumb_mcp, thumb_ip, index_mcp, index_pip, index_dip, middle_mcp, middle_pip, middle_dip, ring_mcp, ring_pip, ring_dip, little_mcp, little_pip, little_dip]
    command_interfaces: [position]
    state_interfaces: [position, velocity]
    allow_nonzero_velocity_at_trajectory_end: true
    allow_partial_joints_goal: false
    interpolation_method: splines
    constraints:
      goal_time: 0.0
      stopped_velocity_tolerance: 0.01
