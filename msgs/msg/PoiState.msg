# One point of interest, inside EnvState.

uint32 id
bool timed
bool low_power
float32 x
float32 y
# Current value V_k(t): timed POIs lose one per step.
float32 value
# Rovers needed at once to capture it.
uint32 coupling
# A low-power POI is capturable and visible to rovers and comms once detected.
bool detected
# Best score so far, max over states of s_k(t).
float32 best_score
