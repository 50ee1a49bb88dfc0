# One typed stage of a manipulation plan.
# move | transfer | regrasp | handoff
string kind
string[] arms
string from_state
string to_state
# When the stage starts and ends in the trajectory (its execution timing).
builtin_interfaces/Duration start_time
builtin_interfaces/Duration end_time
# The search's cost of the stage: its seconds in the paper's timing (velocity limits only).
float64 cost
string comment
