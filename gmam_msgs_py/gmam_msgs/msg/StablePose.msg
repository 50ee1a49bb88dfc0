# An object pose resting on a support surface, with the grasps that reach it.
string surface
geometry_msgs/Pose pose
ArmConfiguration[] grasps
