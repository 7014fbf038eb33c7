# hrc scenario 'default': 6 cans in a 2 x 3 grid, one human
# Frame world: z up, origin on the floor under the robot base, +x from the robot across the
# table toward the human. Metres, radians. Can positions are [x, y] on the table top (or
# [x, y, z] with z = the table top).
name: default
description: "6 cans in a 2 x 3 grid, one human"
table:
  center: [0.45, 0.0, 0.36]   # box centre; top at z = 0.72
  size: [1.2, 1.2, 0.72]      # x [-0.15, 1.05], y [-0.6, 0.6]
robot_base:
  position: [0.0, 0.0, 0.72]  # on the table top, 0.15 m from its edge
  yaw: 3.141592653589793      # the UR5e's DH zero pose stretches along -x_base: pan 0 faces +x
distances:
  d_g: 0.06     # grasp: TCP or hand within this of the can's top centre
  d_obs: 0.02   # static obstacle clearance (table, cans)
  d_hum: 0.20   # a moving arm must stay this far from a hand
  d_far: 0.35   # the rollout's reactive controller moves only with no hand this close
hand_radius: 0.05
cans:
  - {id: can_0, position: [0.400, -0.250], radius: 0.033, height: 0.12}
  - {id: can_1, position: [0.400, 0.000], radius: 0.033, height: 0.12}
  - {id: can_2, position: [0.400, 0.250], radius: 0.033, height: 0.12}
  - {id: can_3, position: [0.580, -0.250], radius: 0.033, height: 0.12}
  - {id: can_4, position: [0.580, 0.000], radius: 0.033, height: 0.12}
  - {id: can_5, position: [0.580, 0.250], radius: 0.033, height: 0.12}
humans:
  - id: human
    start: [1.20, 0.15, 0.90]     # hand rest point, beyond the far table edge (x = 1.05)
    dropoff: [1.25, -0.45, 0.85]
