# A set of arms that acts as one unit (k arms grasping together).
string[] arms
