# Gamepad teleoperation: a pad in the Meshcat page drives the hand in move's
# place (docs/meshcat.md, Teleoperation: the mapping). Press a button on
# the pad with the page in front first; hold the left bumper (the dead-man
# button) to move; B stops and holds; BACK switches between the world and
# the tool frame. jinv keeps to the joint limits and the posture task (strict
# priority) keeps the redundant joints near the start posture.
time_step: 0.001
duration: 600.0
initial_joint_angles_deg: [0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0]
base_in_world: {xyz_mm: [400.0, 200.0, 100.0], rpy_deg: [0.0, 0.0, 30.0]}
tool: {xyz_mm: [0.0, 0.0, 150.0], rpy_deg: [0.0, 180.0, -45.0]}
target: !GamepadTeleop
  frame: world
  deadzone: 0.1
  deadman: true
  # max_unchanged_s: one unchanged reading drives 3 s at most here, 0.5 s
  # on the real arm (a page that froze with a stick held)
joint_task: !Posture
  nominal_deg: [0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0]
  gain: 0.5
mixer:
  joint: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
jinv:
  priority: strict
  joint_limits: {margin_deg: 1.0, time_constant: 0.2}
arm: !KinematicArm {}
meshcat: true
