# gmam_planner cell "eight_arms" (n = 8 arms, k = 1): a line of four stations (issue 34).
#
# Four Baxters stand side by side along +y, 1.9 m apart, all facing +x: robot A at the
# origin, B at y = 1.9, C at y = 3.8, D at y = 5.7.  A robot's left arm (+y) faces the next
# robot's right arm.
#   * start pad (grey) in front of A:            reachable by a_left and a_right only;
#   * station_ab (blue), halfway between A and B: reachable by a_left and b_right only;
#   * station_bc (blue), halfway between B and C: reachable by b_left and c_right only;
#   * station_cd (blue), halfway between C and D: reachable by c_left and d_right only;
#   * goal bin (yellow) in front of D:           reachable by d_left and d_right only.
# Each robot's two arms hand off in the air (as in the Shelves cell) and share the pad in front
# of them where there is one; neighbouring arms of two robots (shoulders 1.28 m apart) hand
# off in the air or through the station between them.  The shoulders of any other pair of arms
# of two robots are at least 1.9 m apart: the preprocessing, which keeps handoffs within
# 0.85 m of both shoulders, finds no handoff for them (at full stretch, 1.22 m, two such arms
# might still meet, far out and past the other arm of one robot), and no surface is within
# reach of both.  The SIGs list the 7 pairs that remain; the object must travel along the line:
# a_left -> b_right -> b_left -> c_right -> c_left -> d_right (the start and goal pads take
# either arm of their robot).  No robot reaches both the start and the goal.
#
# Units: metres, radians, kilograms.  Boxes: size = full extents [x, y, z], position = centre.
# Robot base = pose of the URDF `base` link [x, y, z, yaw]; z = 0.93 puts the pedestal's foot
# on the floor (z = 0).  docs/cell-parameters.md documents every parameter.
/**:
  ros__parameters:
    cell:
      name: eight_arms
    arms: [a_left, a_right, b_left, b_right, c_left, c_right, d_left, d_right]
    k: 1
    # neighbours along the line; a_left:a_right share the start pad, d_left:d_right the bin
    sig_s: ["a_left:a_right", "a_left:b_right", "b_left:c_right", "c_left:d_right", "d_left:d_right"]
    sig_h: ["a_left:a_right", "a_left:b_right", "b_left:b_right", "b_left:c_right", "c_left:c_right",
            "c_left:d_right", "d_left:d_right"]
    robots: [baxter_a, baxter_b, baxter_c, baxter_d]
    robot:
      baxter_a: {model: baxter, base: [0.0, 0.0, 0.93, 0.0]}
      baxter_b: {model: baxter, base: [0.0, 1.9, 0.93, 0.0]}
      baxter_c: {model: baxter, base: [0.0, 3.8, 0.93, 0.0]}
      baxter_d: {model: baxter, base: [0.0, 5.7, 0.93, 0.0]}
    arm:
      a_left: baxter_a/left
      a_right: baxter_a/right
      b_left: baxter_b/left
      b_right: baxter_b/right
      c_left: baxter_c/left
      c_right: baxter_c/right
      d_left: baxter_d/left
      d_right: baxter_d/right
    obstacles: [floor, start_pad, station_ab, station_bc, station_cd, bin]
    obstacle:
      floor: {size: [3.0, 8.7, 0.02], position: [0.5, 2.85, -0.01], color: [0.85, 0.85, 0.85, 1.0]}
      # start pad top at 0.85, in front of A (x in [0.50, 0.80], y in [-0.15, 0.15])
      start_pad: {size: [0.30, 0.30, 0.85], position: [0.65, 0.0, 0.425], color: [0.5, 0.5, 0.55, 1.0]}
      # stations: tops at 0.80, x in [0.50, 0.80], y within 0.10 of the midpoint of two robots
      station_ab: {size: [0.30, 0.20, 0.80], position: [0.65, 0.95, 0.40], color: [0.3, 0.45, 0.75, 1.0]}
      station_bc: {size: [0.30, 0.20, 0.80], position: [0.65, 2.85, 0.40], color: [0.3, 0.45, 0.75, 1.0]}
      station_cd: {size: [0.30, 0.20, 0.80], position: [0.65, 4.75, 0.40], color: [0.3, 0.45, 0.75, 1.0]}
      # goal bin top at 0.75, in front of D
      bin: {size: [0.30, 0.30, 0.75], position: [0.65, 5.7, 0.375], color: [0.95, 0.85, 0.1, 1.0]}
    object:
      size: [0.04, 0.04, 0.14]  # closed side must fit the right gripper (half-round tips, 0.046 m open)
      mass: 0.3
    surfaces:
      start: [start_pad]
      goal: [bin]
      other: [station_ab, station_bc, station_cd]
    preprocessing:
      seed: 1
      stable_poses_per_surface: 6
      grasps_per_pose: 4
      handoffs_per_edge: 8  # twice the other cells': a plan hands the object on five times
      roadmap_milestones: 600
      ik_restarts: 8
      cache_dir: ~/.cache/gmam_planner
      jobs: 2
    planner:
      timeout: 60.0
      goal_tolerance: 0.05
      # G_MAM resolves 3 candidates for every child it samples and keeps the one its arms
      # reach soonest: with the 8 handoffs per edge, plans along this line come out shorter
      # (docs/results.md)
      child_candidates: 3
      bag_dir: ~/.local/share/gmam_planner/bags
      # For real arms (README, "Before a plan goes to real arms"): uncomment, with the
      # figures of your grippers and controllers in place of these examples.
      # check_resolution: 0.002
      # gripper_time: 0.5
      # max_acceleration: 1.5
      # velocity_scaling: 0.5
      # overlap_motions: true  # only where all arms run on one time base
    # collision:
    #   clearance: 0.01
    #   arm_clearance: 0.01
