float64 search_time
uint32 expansions
uint32 transitions
float64 path_duration
uint32 collision_checks
string method
