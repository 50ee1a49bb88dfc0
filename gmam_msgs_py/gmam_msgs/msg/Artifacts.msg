# The preprocessing primitives of a cell (Section IV.A).
string cell_hash
# Gripper poses in the object frame, one per grasp index.
geometry_msgs/Pose[] grasps
StablePose[] stable_poses
Handoff[] handoffs
# Rest configuration per arm.
ArmConfiguration[] home
