/**:
  ros__parameters:
    arm:
      a_left: baxter_a/left
      a_right: baxter_a/right
      b_left: baxter_b/left
      b_right: baxter_b/right
    arms:
    - a_left
    - a_right
    - b_left
    - b_right
    cell:
      name: table
    collision:
      clearance: 0.01
    k: 1
    object:
      mass: 0.3
      size:
      - 0.04
      - 0.04
      - 0.14
    obstacle:
      bin:
        color:
        - 0.95
        - 0.85
        - 0.1
        - 1.0
        position:
        - 1.0
        - 2.55
        - 0.375
        size:
        - 0.3
        - 0.3
        - 0.75
      floor:
        color:
        - 0.85
        - 0.85
        - 0.85
        - 1.0
        position:
        - 0.7
        - 0.8
        - -0.01
        size:
        - 5.0
        - 5.0
        - 0.02
      start_pad:
        color:
        - 0.5
        - 0.5
        - 0.55
        - 1.0
        position:
        - 0.4
        - -0.95
        - 0.425
        size:
        - 0.3
        - 0.3
        - 0.85
      table:
        color:
        - 0.6
        - 0.45
        - 0.3
        - 1.0
        position:
        - 0.725
        - 0.8
        - 0.4
        size:
        - 0.45
        - 2.2
        - 0.8
    obstacles:
    - floor
    - table
    - start_pad
    - bin
    planner:
      bag_dir: ~/.local/share/gmam_planner/bags
      goal_tolerance: 0.05
      timeout: 60.0
    preprocessing:
      cache_dir: ~/.cache/gmam_planner
      grasps_per_pose: 4
      handoffs_per_edge: 4
      ik_restarts: 8
      jobs: 2
      roadmap_milestones: 600
      seed: 1
      stable_poses_per_surface: 6
    robot:
      baxter_a:
        base:
        - 0.0
        - 0.0
        - 0.93
        - 0.0
        model: baxter
      baxter_b:
        base:
        - 1.4
        - 1.6
        - 0.93
        - 3.141592653589793
        model: baxter
    robots:
    - baxter_a
    - baxter_b
    sig_h:
    - a_left:a_right
    - a_left:b_left
    - a_left:b_right
    - a_right:b_left
    - b_left:b_right
    sig_s:
    - a_left:a_right
    - a_left:b_left
    - a_left:b_right
    - a_right:b_left
    - b_left:b_right
    surfaces:
      goal:
      - bin
      other:
      - table
      start:
      - start_pad
