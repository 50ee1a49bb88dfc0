# An edge (mode) of G_MAM between states[source] and states[target].
uint32 source
uint32 target
# regrasp | transfer | move | handoff_transfer | handoff_handoff | handoff_regrasp
string type
# The arms that carry the object along this edge (empty for regrasp/move: all arms move).
string[] acting_arms
