# Transition cost estimates c_{U,V} between automaton states (row-major, NaN = unknown).
string cell_hash
string[] state_names
float64[] costs
