# One arm's joint values, optionally with the index of the grasp it realises.
string arm
float64[] positions
int32 grasp -1
