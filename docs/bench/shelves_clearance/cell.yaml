/**:
  ros__parameters:
    arm:
      left: baxter/left
      right: baxter/right
    arms:
    - left
    - right
    cell:
      name: shelves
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
        - 0.45
        - -1.05
        - 0.35
        size:
        - 0.3
        - 0.3
        - 0.7
      floor:
        color:
        - 0.85
        - 0.85
        - 0.85
        - 1.0
        position:
        - 0.0
        - 0.0
        - -0.01
        size:
        - 4.0
        - 4.0
        - 0.02
      shelf_back:
        color:
        - 0.45
        - 0.3
        - 0.15
        - 1.0
        position:
        - 0.5
        - 1.26
        - 0.685
        size:
        - 0.44
        - 0.02
        - 1.37
      shelf_high:
        color:
        - 0.55
        - 0.35
        - 0.2
        - 1.0
        position:
        - 0.5
        - 1.1
        - 1.04
        size:
        - 0.4
        - 0.3
        - 0.02
      shelf_low:
        color:
        - 0.55
        - 0.35
        - 0.2
        - 1.0
        position:
        - 0.5
        - 1.1
        - 0.74
        size:
        - 0.4
        - 0.3
        - 0.02
      shelf_side_far:
        color:
        - 0.45
        - 0.3
        - 0.15
        - 1.0
        position:
        - 0.71
        - 1.1
        - 0.685
        size:
        - 0.02
        - 0.3
        - 1.37
      shelf_side_near:
        color:
        - 0.45
        - 0.3
        - 0.15
        - 1.0
        position:
        - 0.29
        - 1.1
        - 0.685
        size:
        - 0.02
        - 0.3
        - 1.37
      shelf_top:
        color:
        - 0.55
        - 0.35
        - 0.2
        - 1.0
        position:
        - 0.5
        - 1.1
        - 1.36
        size:
        - 0.44
        - 0.3
        - 0.02
    obstacles:
    - floor
    - shelf_low
    - shelf_high
    - shelf_top
    - shelf_side_near
    - shelf_side_far
    - shelf_back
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
      baxter:
        base:
        - 0.0
        - 0.0
        - 0.93
        - 0.0
        model: baxter
    robots:
    - baxter
    sig_h:
    - left:right
    sig_s:
    - ''
    surfaces:
      goal:
      - bin
      other:
      - ''
      start:
      - shelf_low
      - shelf_high
