# shelf_reach: a Franka Panda moves a can from the middle compartment of a shelf to the upper
# one, reaching in horizontally. A different robot, device and cell from pick_place.
#
# - Robot: Panda from example-robot-data, the two finger joints locked open (0.04 m each), so
#   nq = 7. TCP: `panda_hand_tcp`, the centre between the fingertips. Self-collision pairs come
#   from example-robot-data's panda.srdf.
# - The workbench top is 1 mm below the robot's mounting plane (z = 0).
# - Shelf: 0.30 m deep (x in [0.50, 0.80]), 0.80 m wide, boards with top faces at z = 0.15,
#   0.45 and 0.75, side and back panels; a cone-shaped lamp (a shipped STL mesh) on its top.
# - The can (a cylinder, r = 30 mm) is a static obstacle in the middle compartment; it is not
#   attached while carried. The reach waypoint stops the fingertip centre 60 mm in front of
#   the can's surface.
# - Waypoints are joint configurations [rad]; the comment after each gives T_w_tcp as
#   [x, y, z, qx, qy, qz, qw] (hand z axis along +x, into the shelf).
name: shelf_reach
description: "Panda takes a can out of a shelf's middle compartment and puts it in the upper one."

robot:
  name: panda
  base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}

obstacles:
  - {name: bench, type: box, size: [1.6, 1.6, 0.04], pose: [0.2, 0, -0.021, 0, 0, 0, 1], rgba: [0.7, 0.7, 0.68, 1]}
  - {name: board_low,  type: box, size: [0.30, 0.80, 0.02], pose: [0.65, 0, 0.14, 0, 0, 0, 1], rgba: [0.8, 0.7, 0.5, 1]}
  - {name: board_mid,  type: box, size: [0.30, 0.80, 0.02], pose: [0.65, 0, 0.44, 0, 0, 0, 1], rgba: [0.8, 0.7, 0.5, 1]}
  - {name: board_high, type: box, size: [0.30, 0.80, 0.02], pose: [0.65, 0, 0.74, 0, 0, 0, 1], rgba: [0.8, 0.7, 0.5, 1]}
  - {name: board_top,  type: box, size: [0.30, 0.80, 0.02], pose: [0.65, 0, 1.04, 0, 0, 0, 1], rgba: [0.8, 0.7, 0.5, 1]}
  - {name: side_left,  type: box, size: [0.30, 0.02, 1.05], pose: [0.65, 0.41, 0.525, 0, 0, 0, 1], rgba: [0.7, 0.6, 0.4, 1]}
  - {name: side_right, type: box, size: [0.30, 0.02, 1.05], pose: [0.65, -0.41, 0.525, 0, 0, 0, 1], rgba: [0.7, 0.6, 0.4, 1]}
  - {name: back_panel, type: box, size: [0.02, 0.84, 1.05], pose: [0.81, 0, 0.525, 0, 0, 0, 1], rgba: [0.7, 0.6, 0.4, 1]}
  - {name: can, type: cylinder, radius: 0.03, length: 0.12, pose: [0.72, 0.12, 0.51, 0, 0, 0, 1], rgba: [0.1, 0.4, 0.8, 1]}
  - {name: lamp, type: mesh, file: cone.stl, scale: 1.0, pose: [0.65, -0.25, 1.05, 0, 0, 0, 1], rgba: [0.9, 0.8, 0.2, 1]}

cameras:
  - {name: front, eye: [-0.9, -0.6, 1.3], target: [0.5, 0.0, 0.5], up: [0, 0, 1], fov_y_deg: 55}
  - {name: side,  eye: [0.4, -2.0, 0.9],  target: [0.5, 0.0, 0.5], up: [0, 0, 1], fov_y_deg: 55}
active_camera: front

device: {preset: novint_falcon, stiffness: 250.0}
translation_scale: 2.0
rotation_scale: 1.0

waypoints:
  - {name: home,      q: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]}        # [0.307, 0, 0.487, 1, 0, 0, 0]
  - {name: pre_reach, q: [0.4301, -1.0756, -0.0894, -2.8443, -2.0851, 2.6943, -0.3106]}  # [0.36, 0.12, 0.52, 0, 0.707, 0, 0.707]
  - {name: reach,     q: [0.6917, -0.1571, -0.4795, -2.081, -2.613, 2.7012, 0.2254]}     # [0.63, 0.12, 0.52, 0, 0.707, 0, 0.707] (in front of the can)
  - {name: retreat,   q: [0.49, -1.0866, -0.1324, -2.7816, -1.9496, 2.6818, -0.496]}     # [0.36, 0.12, 0.56, 0, 0.707, 0, 0.707]
  - {name: pre_place, q: [0.7926, -1.1003, -0.5255, -1.9973, -0.9772, 2.5585, -1.9916]}  # [0.36, -0.15, 0.88, 0, 0.707, 0, 0.707]
  - {name: place,     tcp: [0.62, -0.15, 0.88, 0, 0.7071068, 0, 0.7071068]}              # solved by IK (upper compartment)
