# One agent as the simulator holds it, inside EnvState.

uint8 ROVER=0
uint8 DRONE=1
uint8 COMMS=2

string agent_id
uint8 species
float32 x
float32 y
# Drone height dz; 0 on the ground.
float32 z
# Current observation radius: rover o, comms 5 moving or 15 settled, drone footprint 5 dz.
float32 radius
# Fraction of the start energy left; 1 when unlimited (comms, the classic domain).
float32 energy
bool settled
bool active
