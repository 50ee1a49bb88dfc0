# A high-level state of G_MAM.
uint8 STABLE=0
uint8 HANDOFF=1

string name
uint8 kind
# STABLE: one k-arm set grasping the object at a stable pose.
# HANDOFF: the two k-arm sets that hold the object together.
ArmSet[] arm_sets
