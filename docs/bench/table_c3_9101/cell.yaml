# gmam_planner cell "table" (Dobson & Bekris 2015, Fig. 1 / Fig. 10 right / Fig. 11 right).
#
# Two Baxters (n = 4 arms, k = 1) face each other across a table, staggered sideways:
# robot A at the origin facing +x, robot B at (1.4, 1.6) facing -x (diagonally opposite).
#   * start pad (orange-grey) at A's front-right: reachable by a_right only;
#   * goal bin (yellow) at B's front-right:       reachable by b_right only;
#   * the table in between ("other" surface): every arm reaches part of it.
# The two right arms are on opposite corners: they share no reachable point (IK on a 0.1 m
# grid at heights 1.1 and 1.3 m), so they can neither hand off nor share a surface.  The same-
# robot pairs and a_left/b_left hand off in the air and share parts of the table top.  The
# cross pairs a_left/b_right and a_right/b_left reach a common region only near full stretch
# (shoulders about 2.05 m apart): the SIGs list them (paper Fig. 11), but the preprocessing,
# which keeps handoffs within 0.85 m of both shoulders, finds no handoff or shared stable pose
# for them.  (Facing robots cannot have the right arms out of reach of each other AND the cross
# pairs close: |A_R - B_R| <= |A_R - B_L| + |B_L - B_R|.)  The shortest route is therefore
# a_right -> a_left -> b_left -> b_right.  No single arm reaches both the start and the goal.
#
# Units: metres, radians, kilograms.  Boxes: size = full extents [x, y, z], position = centre.
# Robot base = pose of the URDF `base` link [x, y, z, yaw]; z = 0.93 puts the pedestal's foot
# on the floor (z = 0).  docs/cell-parameters.md documents every parameter.
/**:
  ros__parameters:
    cell:
      name: table
    arms: [a_left, a_right, b_left, b_right]
    k: 1
    # all pairs except a_right:b_right
    sig_s: ["a_left:a_right", "a_left:b_left", "a_left:b_right", "a_right:b_left", "b_left:b_right"]
    sig_h: ["a_left:a_right", "a_left:b_left", "a_left:b_right", "a_right:b_left", "b_left:b_right"]
    robots: [baxter_a, baxter_b]
    robot:
      baxter_a: {model: baxter, base: [0.0, 0.0, 0.93, 0.0]}
      baxter_b: {model: baxter, base: [1.4, 1.6, 0.93, 3.141592653589793]}
    arm:
      a_left: baxter_a/left
      a_right: baxter_a/right
      b_left: baxter_b/left
      b_right: baxter_b/right
    obstacles: [floor, table, start_pad, bin]
    obstacle:
      floor: {size: [5.0, 5.0, 0.02], position: [0.7, 0.8, -0.01], color: [0.85, 0.85, 0.85, 1.0]}
      # table top at 0.80: x in [0.50, 0.95], y in [-0.3, 1.9] (between the pedestals)
      table: {size: [0.45, 2.20, 0.80], position: [0.725, 0.80, 0.40], color: [0.6, 0.45, 0.3, 1.0]}
      # start pad top at 0.85 (A's front-right)
      start_pad: {size: [0.30, 0.30, 0.85], position: [0.40, -0.95, 0.425], color: [0.5, 0.5, 0.55, 1.0]}
      # goal bin top at 0.75 (B's front-right)
      bin: {size: [0.30, 0.30, 0.75], position: [1.00, 2.55, 0.375], color: [0.95, 0.85, 0.1, 1.0]}
    object:
      size: [0.04, 0.04, 0.14]  # closed side must fit the right gripper (half-round tips, 0.046 m open)
      mass: 0.3
    surfaces:
      start: [start_pad]
      goal: [bin]
      other: [table]
    preprocessing:
      seed: 1
      stable_poses_per_surface: 6
      grasps_per_pose: 4
      handoffs_per_edge: 4
      roadmap_milestones: 600
      ik_restarts: 8
      cache_dir: ~/.cache/gmam_planner
      jobs: 2
    planner:
      timeout: 60.0
      goal_tolerance: 0.05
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
