# What sim_node publishes after every reset and every step (topic `observation`).
# Lockstep: the agent answers an observation that is not episode_over with an ntk_sac/Action
# carrying the same episode and step; the simulator then advances exactly one agent step.
std_msgs/Header header  # stamp: simulation time (the /clock value); frame_id: the world frame
string task             # task name, e.g. cartpole_swingup
uint32 episode          # episode index since the node started, from 0
uint32 step             # agent steps taken in this episode (0 right after a reset)
float32[] observation   # the task's state observation, in the reference (dm_control) order
float64 reward          # reward of the step that led here, summed over the action repeat (0 after a reset)
bool terminal           # the episode ended in a terminal state (never in DMC tasks)
bool truncated          # the episode ended at the time limit
bool unstable           # the simulation became unstable: the episode ended, drop the last transition
bool episode_over       # terminal || truncated || unstable: do not answer; a reset follows
