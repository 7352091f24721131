# Press and slide on the real-arm path: pa10vel to the driver, the wrist
# sensor's lcmt_force_torque on PA10_FORCE_TORQUE from the sensor process.
# With the emulators (three terminals):
#   pa10drake driver --emulate --initial-positions-deg 0 45 0 100 0 35 0
#   pa10drake ft-sensor diagrams/hardware_press.yaml
#   pa10drake hw diagrams/hardware_press.yaml
duration: 14.0
initial_joint_angles_deg: [0.0, 45.0, 0.0, 100.0, 0.0, 35.0, 0.0]
tool: {xyz_mm: [0.0, 0.0, 150.0], rpy_deg: [0.0, 180.0, -45.0],
       mass_kg: 0.5, com_mm: [0.0, 0.0, 60.0]}
frm_ctrl: {k_pv: 0.2}
arm: !HardwareArm {}
obstacles:
  - name: table
    shape: !Box {size_mm: [1600.0, 1400.0, 50.0]}
    pose: {xyz_mm: [700.0, 300.0, 75.0]}
    touch: true
force_sensor: {lcm_channel: PA10_FORCE_TORQUE, timeout_s: 0.05,
               limit_n: 150.0}
force_task: !PressAndSlide
  force_n: 10.0
  axis: "-z"
  slide_mm: [200.0, 0.0, 0.0]
  slide_speed_mm_s: 20.0
meshcat: false
