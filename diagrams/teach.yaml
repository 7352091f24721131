# Teach by showing (docs/teach.md): the dynamic arm under hand guiding, the
# tool's turning held where it starts (the pose sliders' target: on the real
# arm the measured start, so nothing turns that nobody turned; the sliders
# turn it on purpose). In the page, ctrl-drag on the tool
# (Drake 1.56 or later) and the hand follows; press the page's "record
# pose" button, the pad's A or Enter in the terminal for a pose. With
# `teach:` the hand's path is recorded too.
#
#   pa10drake sim diagrams/teach.yaml --teach taught.yaml
#   pa10drake sim taught.yaml
#
# On the real arm (`pa10drake hw diagrams/teach.yaml --teach taught.yaml`)
# the wrist sensor's readings guide the hand.
arm: !DynamicArm {}
duration: 60.0
initial_hand_pose: {xyz_mm: [950, 500, 400], rpy_deg: [0, 0, 75]}
target: !PoseTeleop {}
tool: {xyz_mm: [0, 0, 150], rpy_deg: [0, 180, -45], mass_kg: 1.0, com_mm: [0, 0, 75]}
force_task: !HandGuiding {}
teach: {path_every_mm: 5, path_every_deg: 2}
