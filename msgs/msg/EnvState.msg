# The whole world on one state. Topic: /env/state, every state of every episode.

std_msgs/Header header
uint32 episode
uint32 step
AgentState[] agents
PoiState[] pois
# The team fitness so far: the sum of the POIs' best scores.
float64 team_fitness
