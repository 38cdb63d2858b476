# One environment transition (s, a, r, s') of a task, as logged to rosbag and replayed into the
# pretraining node. Pretraining pairs (s, a) with (s', a'), a' being the action of the next
# message of the same episode.
std_msgs/Header header
string task             # task name, e.g. cartpole_swingup
uint32 episode          # episode index within the run
uint32 step             # agent step within the episode, from 0
float32[] observation   # s
float32[] action        # a, in [-1, 1]
float64 reward          # r(s, a)
float32[] next_observation  # s'
bool terminal           # the episode ended in a terminal state (never in DMC tasks)
bool truncated          # the episode ended at the time limit (bootstrap through it)
