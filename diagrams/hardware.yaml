# The default tour on the real arm: the same control diagram, with pa10vel
# (LCM to the driver process) where vel_7dof was. The specification's
# figure 2-3 has no display either: `meshcat: false` with `collision: null`
# builds exactly it; `meshcat: true` (below) also shows the measured arm in
# Meshcat, and the collision guard (the default) keeps it off the table.
# Start the driver first:
#   pa10drake driver --emulate        (the emulator backend; the vendor's
#                                      library is not available here)
#   pa10drake hw diagrams/hardware.yaml
# The arm starts wherever the driver reports it; initial_joint_angles_deg
# is only the emulator's suggested start (pa10drake driver's default).
time_step: 0.001
duration: 30.0
initial_joint_angles_deg: [0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0]
base_in_world: {xyz_mm: [400.0, 200.0, 100.0], rpy_deg: [0.0, 0.0, 30.0]}
tool: {xyz_mm: [0.0, 0.0, 150.0], rpy_deg: [0.0, 180.0, -45.0]}
frm_ctrl: {k_pv: 1.0, v_m: 200.0, k_pr: 200.0, tolerance: 1.0}
target: !Waypoints
  poses:
    - {xyz_mm: [950.0, 720.0, 500.0], rpy_deg: [0.0, 0.0, 105.0]}
    - {xyz_mm: [1100.0, 400.0, 300.0], rpy_deg: [15.0, 0.0, 75.0]}
    - {xyz_mm: [800.0, 300.0, 450.0], rpy_deg: [0.0, -20.0, 45.0]}
    - {xyz_mm: [950.0, 520.0, 340.0], rpy_deg: [0.0, 0.0, 75.0]}
  dwell_time: 0.5
arm: !HardwareArm
  lcm: {lcm_url: "udpm://239.255.76.67:7667?ttl=0"}
  command_period: 0.005
  wait_timeout: 5.0
meshcat: true
