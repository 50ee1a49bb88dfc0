# One typed stage of a manipulation plan.
# move | transfer | regrasp | handoff
string kind
string[] arms
string from_state
string to_state
builtin_interfaces/Duration start_time
builtin_interfaces/Duration end_time
float64 cost
string comment
