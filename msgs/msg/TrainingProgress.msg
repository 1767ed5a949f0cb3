# The learner after each ecological step. Topic: /learner/progress.

std_msgs/Header header
# Ecological step (1-based).
uint32 iteration
# Species names; mu and archive_sizes are in this order.
string[] species
# Team composition distribution mu.
float32[] mu
# Island archive sizes.
uint32[] archive_sizes
float64 best_team_fitness
float64 mean_team_fitness
