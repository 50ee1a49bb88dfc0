# One arm's PRM* roadmap in its own configuration space.
string arm
string[] joint_names
uint32 dof
# Row-major vertex configurations, len = dof * vertex_count.
float64[] vertices
# Undirected edges as vertex index pairs, len = 2 * edge_count.
uint32[] edges
# Edge costs (rad, Euclidean in C-space), len = edge_count.
float64[] edge_costs
