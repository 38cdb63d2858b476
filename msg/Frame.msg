# One camera frame of a pixel experience bag (`ntk_sac collect --pixels`, topic `frame`): what the
# task's camera shows after `step` agent steps of `episode` (step 0: right after the reset). The
# transition (episode, k) of the same bag observes the frame stack ending at frame k and moves to
# the stack ending at frame k + 1; stacks are built when the bag is read (docs/pretraining.md).
std_msgs/Header header  # stamp: that of transition (episode, step) (the next one's after the last)
string task
uint32 episode
uint32 step
sensor_msgs/Image image  # rgb8, rows top-down, square (84x84 by default)
