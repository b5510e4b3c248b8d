# pick_place: the paper's Fig. 8 task (Perez & Rosell), a block moved from the top of desk A
# to the floor under desk B by a 6-axis industrial arm teleoperated with a Phantom.
#
# - Robot: UR10 from example-robot-data stands in for the Staubli TX90 (same reach class,
#   ~1.3 m). It stands on the floor at the world origin; the TCP is the tool flange `tool0`
#   (no gripper is modelled). Its self-collision pairs come from a sampled allowed-collision
#   matrix because example-robot-data ships no UR10 SRDF.
# - The floor's top face is 1 mm below the robot's mounting plane (z = 0), so the static
#   base link does not touch it.
# - Desks: a 40 mm top on four 50 mm legs, 0.75 m high, so the space under desk B (0.71 m
#   clear) is reachable between its legs.
# - The block (60 x 60 x 100 mm) is a static obstacle on desk A. It is not attached to the
#   robot while carried: the grasp waypoint keeps tool0 30 mm above the block top (z = 0.85;
#   the nearest robot body, wrist_3_link, is 30 mm away) and `place` keeps tool0 60 mm above
#   where the block's top would be on the floor (z = 0.10).
# - Waypoints are joint configurations [rad] (the most robust choice); the comment after
#   each gives its TCP pose T_w_tcp as [x, y, z, qx, qy, qz, qw] (tool0 pointing down).
#   The TCP path home -> place is about 2.5 m long, so with translation_scale 4 the
#   Phantom Omni's 160 x 120 x 70 mm box (0.64 x 0.48 x 0.28 m in the robot's space)
#   needs several re-synchronizations.
name: pick_place
description: "Fig. 8: UR10 moves a block from the top of desk A to the floor under desk B."

robot:
  name: ur10
  base: [0, 0, 0, 0, 0, 0, 1]
  tcp_frame: tool0
  q_home: [-0.7854, -2.0, 2.2, -1.77, -1.5708, 0.0]

obstacles:
  - {name: floor, type: box, size: [4.0, 4.0, 0.05], pose: [0, 0, -0.026, 0, 0, 0, 1], rgba: [0.75, 0.75, 0.72, 1]}
  # desk A: x in [0.6, 1.2], y in [-0.6, 0.6]
  - {name: desk_a_top,  type: box, size: [0.6, 1.2, 0.04],   pose: [0.9, 0.0, 0.73, 0, 0, 0, 1],      rgba: [0.55, 0.38, 0.22, 1]}
  - {name: desk_a_leg1, type: box, size: [0.05, 0.05, 0.71], pose: [0.625, -0.575, 0.355, 0, 0, 0, 1], rgba: [0.3, 0.3, 0.3, 1]}
  - {name: desk_a_leg2, type: box, size: [0.05, 0.05, 0.71], pose: [1.175, -0.575, 0.355, 0, 0, 0, 1], rgba: [0.3, 0.3, 0.3, 1]}
  - {name: desk_a_leg3, type: box, size: [0.05, 0.05, 0.71], pose: [0.625, 0.575, 0.355, 0, 0, 0, 1],  rgba: [0.3, 0.3, 0.3, 1]}
  - {name: desk_a_leg4, type: box, size: [0.05, 0.05, 0.71], pose: [1.175, 0.575, 0.355, 0, 0, 0, 1],  rgba: [0.3, 0.3, 0.3, 1]}
  # desk B: x in [-0.6, 0.6], y in [-1.3, -0.7]; the robot reaches under it from its y = -0.7 side
  - {name: desk_b_top,  type: box, size: [1.2, 0.6, 0.04],   pose: [0.0, -1.0, 0.73, 0, 0, 0, 1],     rgba: [0.55, 0.38, 0.22, 1]}
  - {name: desk_b_leg1, type: box, size: [0.05, 0.05, 0.71], pose: [-0.575, -1.275, 0.355, 0, 0, 0, 1], rgba: [0.3, 0.3, 0.3, 1]}
  - {name: desk_b_leg2, type: box, size: [0.05, 0.05, 0.71], pose: [0.575, -1.275, 0.355, 0, 0, 0, 1],  rgba: [0.3, 0.3, 0.3, 1]}
  - {name: desk_b_leg3, type: box, size: [0.05, 0.05, 0.71], pose: [-0.575, -0.725, 0.355, 0, 0, 0, 1], rgba: [0.3, 0.3, 0.3, 1]}
  - {name: desk_b_leg4, type: box, size: [0.05, 0.05, 0.71], pose: [0.575, -0.725, 0.355, 0, 0, 0, 1],  rgba: [0.3, 0.3, 0.3, 1]}
  # the block, on desk A (top face at z = 0.85)
  - {name: block, type: box, size: [0.06, 0.06, 0.10], pose: [0.75, 0.1, 0.80, 0, 0, 0, 1], rgba: [0.85, 0.15, 0.1, 1]}

# front and back face each other across the cell (Fig. 4); side looks along desk A.
cameras:
  - {name: front, eye: [2.25, -2.3, 1.6], target: [0.4, -0.45, 0.5], up: [0, 0, 1], fov_y_deg: 50, width: 640, height: 480}
  - {name: back,  eye: [-1.45, 1.4, 1.6], target: [0.4, -0.45, 0.5], up: [0, 0, 1], fov_y_deg: 50, width: 640, height: 480}
  - {name: side,  eye: [2.25, 1.4, 1.4],  target: [0.4, -0.45, 0.5], up: [0, 0, 1], fov_y_deg: 50, width: 640, height: 480}
active_camera: front

device: phantom_omni
translation_scale: 4.0
rotation_scale: 1.0

waypoints:
  - {name: home,      q: [-0.7854, -2.0, 2.2, -1.77, -1.5708, 0.0]}              # [0.414, -0.182, 0.478, -0.383, 0.924, 0, 0]
  - {name: pre_grasp, q: [-0.0859, -1.2767, 0.5983, -0.8924, -1.5708, -0.0859]}  # [0.75, 0.1, 0.98, -0.707, 0.707, 0, 0]
  - {name: grasp,     q: [-0.0859, -1.3996, 0.9633, -1.1345, -1.5708, -0.0859]}  # [0.75, 0.1, 0.88, -0.707, 0.707, 0, 0]
  - {name: lift,      q: [-0.0859, -1.1798, 0.3582, -0.7491, -1.5708, -0.0859]}  # [0.75, 0.1, 1.02, 0.707, -0.707, 0, 0]
  - {name: pre_place, q: [-1.7442, -1.0782, 1.4621, -1.9547, -1.5708, -0.1734]}  # [0.0, -0.95, 0.36, 0, 1, 0, 0] (under desk B)
  - {name: place,     q: [-1.7442, -0.9123, 1.5908, -2.2492, -1.5708, -0.1734]}  # [0.0, -0.95, 0.16, 0, 1, 0, 0] (on the floor)
