# The multi-arm manipulation graph G_MAM of a cell.
string[] arms
uint32 k
bool exhaustive
AutomatonState[] states
AutomatonEdge[] edges
