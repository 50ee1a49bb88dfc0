# Seconds of online query resolution: from the IK of the grasps at the request's own start
# and goal poses, through the search, its 0.01 rad verification and shortcutting, to the plan.
float64 search_time
# G_MAM: nodes expanded; Random-MMP: tree iterations.
uint32 expansions
uint32 transitions
# The paper's path quality (s): the plan at the URDF velocity limits, velocity changing
# instantly.  The trajectory's own timing (planner.velocity_scaling, planner.max_acceleration)
# can be longer; by default it is this.
float64 path_duration
uint32 collision_checks
string method
# the plan as the search found it, before mode-level shortcutting (gmam only; for the
# other methods the same as transitions and path_duration), and the shortcuts taken
uint32 found_transitions
float64 found_path_duration
uint32 shortcuts
# Seconds from the query's start to the first verified plan, and that plan's path as found;
# then how many better plans the search found after it within planner.planning_time (0 for
# the other methods, whose first plan is their plan).
float64 first_plan_time
float64 first_path_duration
uint32 improvements
# Every better plan as it was found: seconds from the query's start, and its path_duration
# (the plan as it would have been returned then).  Times increase, paths decrease, and the
# last path is path_duration.
float64[] improvement_times
float64[] improvement_path_durations
