# Joint-space mode of the specification: Meshcat sliders (one per joint,
# ranged to its speed limit) → j_jacob → mixer.joint with weight 1, the
# Cartesian task off (weight 0; move holds its home frame, not drawn).
# Press "stop" to zero every slider.
time_step: 0.001
duration: 600.0
initial_joint_angles_deg: [0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0]
base_in_world: {xyz_mm: [400.0, 200.0, 100.0], rpy_deg: [0.0, 0.0, 30.0]}
tool: {xyz_mm: [0.0, 0.0, 150.0], rpy_deg: [0.0, 180.0, -45.0]}
mixer:
  cartesian: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  joint: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
joint_task: !JointTeleop {}
target: !Waypoints {poses: []}
arm: !KinematicArm {}
meshcat: true
