# One agent's answer to the observation of `step`. Topic: /<agent_id>/action.

std_msgs/Header header
string agent_id
# The step whose observation this answers; an action for any other step is stale and ignored.
uint32 step
# Three values, clamped by the simulator to their ranges:
#   rover: dx, dy in [-2, 2]; observation radius o in [3, 10]
#   drone: dx, dy in [-2, 2]; height dz in [1, 3]
#   comms: dx, dy in [-2, 2]; settle in [0, 1] (>= 0.5 settles for good)
float32[] data
