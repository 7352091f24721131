# The default tour (also pa10drake's embedded default): the PA10 on a base
# offset and turned in the world, the specification's tool (150 mm along the
# flange z, Ry(pi) Rz(pi/4) = Rz(-pi/4) Ry(pi), i.e. rpy 0 180 -45, as
# Drake's RollPitchYaw is Rz(yaw) Ry(pitch) Rx(roll)), four waypoints in the
# world frame reached one after another. Lengths in mm, angles in degrees.
time_step: 0.001
duration: 30.0
initial_joint_angles_deg: [0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0]
base_in_world: {xyz_mm: [400.0, 200.0, 100.0], rpy_deg: [0.0, 0.0, 30.0]}
tool: {xyz_mm: [0.0, 0.0, 150.0], rpy_deg: [0.0, 180.0, -45.0]}
frm_ctrl: {k_pv: 1.0, v_m: 200.0, k_pr: 200.0, tolerance: 1.0}
mixer:
  cartesian: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  joint: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
joint_task: !JointVelocities
  velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
target: !Waypoints
  poses:
    - {xyz_mm: [950.0, 720.0, 500.0], rpy_deg: [0.0, 0.0, 105.0]}
    - {xyz_mm: [1100.0, 400.0, 300.0], rpy_deg: [15.0, 0.0, 75.0]}
    - {xyz_mm: [800.0, 300.0, 450.0], rpy_deg: [0.0, -20.0, 45.0]}
    - {xyz_mm: [950.0, 520.0, 340.0], rpy_deg: [0.0, 0.0, 75.0]}
  dwell_time: 0.5
  loop: false
arm: !KinematicArm {}
# A table under the arm, its top at the base's mounting surface; the
# collision guard keeps every checked pair 20 mm apart.
obstacles:
  - name: table
    shape: !Box {size_mm: [1600.0, 1400.0, 50.0]}
    pose: {xyz_mm: [700.0, 300.0, 75.0]}
collision: {safety_distance_mm: 20.0, influence_distance_mm: 100.0,
            allow_unsafe_start: false}
meshcat: true
