# Press on the table with 10 N and slide 200 mm along world x at 20 mm/s
# (simulation: the dynamic arm, Drake's contact). The tool starts 12 mm
# above the table, pointing down; the force loop drives world -z (the
# mixer's force row), frm_ctrl the other five axes.
duration: 14.0
initial_joint_angles_deg: [0.0, 45.0, 0.0, 100.0, 0.0, 35.0, 0.0]
tool: {xyz_mm: [0.0, 0.0, 150.0], rpy_deg: [0.0, 180.0, -45.0],
       mass_kg: 0.5, com_mm: [0.0, 0.0, 60.0]}
frm_ctrl: {k_pv: 0.2}
arm: !DynamicArm {}
obstacles:
  - name: table
    shape: !Box {size_mm: [1600.0, 1400.0, 50.0]}
    pose: {xyz_mm: [700.0, 300.0, 75.0]}
    touch: true
force_sensor: {filter_hz: 30.0, limit_n: 150.0}
force_task: !PressAndSlide
  force_n: 10.0
  axis: "-z"
  frame: world
  slide_mm: [200.0, 0.0, 0.0]
  slide_speed_mm_s: 20.0
