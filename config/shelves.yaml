# gmam_planner cell "shelves" (Dobson & Bekris 2015, Fig. 10 left / Fig. 11 left).
#
# One Baxter (n = 2 arms, k = 1) at the origin facing +x.  A two-board shelf unit stands at
# the robot's front-left (opening towards -y, i.e. towards the robot's midline): only the LEFT
# arm reaches into it.  The yellow goal bin stands at the front-right: only the RIGHT arm
# reaches its top.  No support surface is reachable by both arms, so SIG_s is empty and the
# object must be handed off in the air in front of the robot (SIG_h = left:right).
#
# Units: metres, radians, kilograms.  Boxes: size = full extents [x, y, z], position = centre.
# Robot base = pose of the URDF `base` link [x, y, z, yaw]; z = 0.93 puts the pedestal's foot
# on the floor (z = 0).  docs/cell-parameters.md documents every parameter.
/**:
  ros__parameters:
    cell:
      name: shelves
    arms: [left, right]
    k: 1
    sig_s: [""]            # no transfer through a stable pose
    sig_h: ["left:right"]  # handoff in the air
    robots: [baxter]
    robot:
      baxter: {model: baxter, base: [0.0, 0.0, 0.93, 0.0]}
    arm:
      left: baxter/left
      right: baxter/right
    obstacles: [floor, shelf_low, shelf_high, shelf_top, shelf_side_near, shelf_side_far, shelf_back, bin]
    obstacle:
      floor: {size: [4.0, 4.0, 0.02], position: [0.0, 0.0, -0.01], color: [0.85, 0.85, 0.85, 1.0]}
      # shelf unit: x in [0.30, 0.70], y in [0.95, 1.25]; boards' top faces at 0.75 and 1.05
      shelf_low: {size: [0.40, 0.30, 0.02], position: [0.50, 1.10, 0.74], color: [0.55, 0.35, 0.2, 1.0]}
      shelf_high: {size: [0.40, 0.30, 0.02], position: [0.50, 1.10, 1.04], color: [0.55, 0.35, 0.2, 1.0]}
      shelf_top: {size: [0.44, 0.30, 0.02], position: [0.50, 1.10, 1.36], color: [0.55, 0.35, 0.2, 1.0]}
      shelf_side_near: {size: [0.02, 0.30, 1.37], position: [0.29, 1.10, 0.685], color: [0.45, 0.3, 0.15, 1.0]}
      shelf_side_far: {size: [0.02, 0.30, 1.37], position: [0.71, 1.10, 0.685], color: [0.45, 0.3, 0.15, 1.0]}
      shelf_back: {size: [0.44, 0.02, 1.37], position: [0.50, 1.26, 0.685], color: [0.45, 0.3, 0.15, 1.0]}
      # goal bin, top face at 0.70
      bin: {size: [0.30, 0.30, 0.70], position: [0.45, -1.05, 0.35], color: [0.95, 0.85, 0.1, 1.0]}
    object:
      size: [0.04, 0.04, 0.14]  # closed side must fit the right gripper (half-round tips, 0.046 m open)
      mass: 0.3
    surfaces:
      start: [shelf_low, shelf_high]
      goal: [bin]
      other: [""]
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
