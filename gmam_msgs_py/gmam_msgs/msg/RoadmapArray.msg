# Roadmaps of every arm of a cell, with the cache key they were built from.
string cell_hash
Roadmap[] roadmaps
