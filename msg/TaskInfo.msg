# Static description of the simulated task (latched topic `task_info`, and the `get_task_info` service).
string task               # task name, e.g. cartpole_swingup
uint32 obs_dim            # observation size
uint32 action_dim         # action size
float32[] action_low      # lower action bound per dimension (-1: actions are normalised)
float32[] action_high     # upper action bound per dimension (+1)
string[] actuator_names   # the model's actuators, in action order
float64 control_timestep  # seconds per control step of the task (before the action repeat)
uint32 physics_substeps   # mj_step calls per control step
uint32 action_repeat      # control steps per agent step (rewards are summed)
float64 step_duration     # seconds of simulation time per agent step: control_timestep * action_repeat
uint32 episode_length     # agent steps per episode
string world_frame        # tf frame of the MuJoCo world (REP 103: x forward, z up)
string[] body_frames      # tf frames published for the model's bodies (child frames of world_frame)
string camera             # MuJoCo camera of the `camera/image_raw` topic
string camera_frame       # tf frame of its images (REP 103 optical frame: z forward, x right, y down)
uint32 image_width
uint32 image_height
uint64 seed               # seed of the first episode
bool lockstep             # true: one agent step per action; false: free running at realtime_factor
float64 realtime_factor   # free-running speed relative to real time
