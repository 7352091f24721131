# The hand held still while the elbow swings: the elbow-swivel task (the
# arm angle of the 7-axis arm) through j_jacob into the mixer's joint rows,
# solved by jinv with strict priority in the null space of the hand task.
# The single waypoint is the tool's start pose (in the world frame).
time_step: 0.001
duration: 20.0
initial_joint_angles_deg: [0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0]
base_in_world: {xyz_mm: [400.0, 200.0, 100.0], rpy_deg: [0.0, 0.0, 30.0]}
tool: {xyz_mm: [0.0, 0.0, 150.0], rpy_deg: [0.0, 180.0, -45.0]}
mixer:
  cartesian: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  joint: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
jinv: {priority: strict}
joint_task: !ElbowSwing {amplitude_deg: 50.0, period: 10.0, gain: 2.0}
target: !Waypoints
  poses:
    - {xyz_mm: [954.855716, 520.346097, 336.711432], rpy_deg: [0.0, 0.0, 75.0]}
arm: !KinematicArm {}
meshcat: true
