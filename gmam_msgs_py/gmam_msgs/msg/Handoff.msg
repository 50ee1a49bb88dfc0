# An object pose in the air held simultaneously by two k-arm sets.
string state
geometry_msgs/Pose pose
ArmConfiguration[] first
ArmConfiguration[] second
