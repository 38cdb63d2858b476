# One finished episode of an agent (agent_node's topic `episode_stats`).
std_msgs/Header header  # stamp: simulation time of the episode's last observation
string task
uint32 episode          # the simulator's episode index
float64 episode_return  # undiscounted sum of rewards
uint32 length           # agent steps in the episode
uint64 total_steps      # training environment steps taken so far (evaluation steps excluded)
bool eval               # true for a deterministic evaluation episode
