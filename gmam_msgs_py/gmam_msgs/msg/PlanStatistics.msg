float64 search_time
uint32 expansions
uint32 transitions
float64 path_duration
uint32 collision_checks
string method
# the plan as the search found it, before mode-level shortcutting (gmam only; for the
# other methods the same as transitions and path_duration), and the shortcuts taken
uint32 found_transitions
float64 found_path_duration
uint32 shortcuts
