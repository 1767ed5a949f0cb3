# What the simulator shows one agent on one state: the agent answers with an AgentAction for the
# same step. Topic: /<agent_id>/observation.

uint8 ROVER=0
uint8 DRONE=1
uint8 COMMS=2

# stamp: the simulation time of the state (one second per step); frame_id: "world".
std_msgs/Header header
# "rover_0", "drone_3", "comms_1", ...: species name and index within the species.
string agent_id
# ROVER, DRONE or COMMS.
uint8 species
# The state this observation is of (0 is the initial state).
uint32 step
# The observation vector: rovers and comms 25 values (27 with the own position), drones 901
# (903): four quadrants x six densities, then the energy fraction (rovers and comms); a 15 x 15
# x 4 camera grid, then the energy fraction (drones); then (x / W, y / H) when the scenario
# observes positions. All zeros once the agent is inactive.
float32[] data
# True on the last state of the episode: no action is expected for it.
bool done
