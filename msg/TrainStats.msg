# Training statistics of agent_node (topic `train_stats`, every `stats_every` training steps).
std_msgs/Header header
uint64 step               # training environment steps taken
uint64 updates            # SAC updates done
float64 critic_loss
float64 actor_loss
float64 alpha_loss
float64 alpha             # temperature
float64 mean_q            # mean Q of the critic on the last batch
float64 entropy           # mean -log pi on the last batch
float64 steps_per_second  # environment steps per wall-clock second since the last message
