# A recorded copy of a PlanManipulation request (written to bags).
geometry_msgs/Pose object_start
geometry_msgs/Pose object_goal
float64 goal_tolerance
string method
float64 timeout
uint32 seed
sensor_msgs/JointState start_state
string start_holding
float64 planning_time
