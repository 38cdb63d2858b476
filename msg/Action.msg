# An agent's action for one observation (topic `action`), in [-1, 1]^action_dim.
# In lockstep mode the simulator steps only on an action whose episode and step equal those of the
# observation it last published; other actions are stale and rejected without stepping.
std_msgs/Header header
uint32 episode          # episode of the observation this action answers
uint32 step             # step of the observation this action answers
float32[] action        # values outside [-1, 1] are clipped (and counted); NaN/inf rejects the action
