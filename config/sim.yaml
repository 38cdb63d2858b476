# sim_node parameters (private, loaded with <rosparam command="load" ns="sim" .../>). Defaults in code.
task: cartpole_swingup     # task name (`ntk_sac tasks` lists them)
seed: 0                    # run seed: episode e starts from tasks::episode_seed(seed, e), as in `ntk_sac collect`
action_repeat: 1           # control steps per agent step (rewards summed); pytorch_sac on DMC: 1
lockstep: true             # true: one agent step per ntk_sac/Action of the current step; false: free running
realtime_factor: 1.0       # free running only: simulation speed relative to wall time, in [0.001, 1000]
world_frame: world         # tf parent frame of every body (REP 103: x forward, z up)
frame_prefix: ""           # prepended to body frame names, e.g. "seed1/" for instances in namespaces
publish_tf: true           # publish /tf (world -> bodies) when someone subscribes
tf_every: 1                # publish tf every N agent steps (and after every reset)
publish_clock: true        # publish /clock (sim time); one simulator per ROS master should do it
render: false              # render images every step even without subscribers (else only when subscribed)
image_width: 84            # camera/image_raw size (rgb8), each side in [1, 4096]; camera/camera_info follows it
image_height: 84
max_episodes: 0            # 0: run forever; N: stop after N episodes
auto_reset: true           # start the next episode of the sequence at once; false: wait for a `reset`
                           # call (agent_node starts every episode itself: train.launch sets false)
shutdown_when_done: true   # after max_episodes, shut the node down (1 s later, so bags get the last messages)
wait_for_subscribers: 0    # do not start before `transition` has this many subscribers (1 for rosbag record)
resend_period: 1.0         # wall seconds without a valid action before the current observation is resent
                           # (with its camera frame, if subscribed), in [0.001, 3600]
max_rate: 0                # lockstep: at most this many steps per wall second, in [0.001, 1e6]; 0: as fast
                           # as the agent.
                           # rosbag record subscribes with a fixed queue of 100 messages and drops what it
                           # cannot write in time: collect.launch caps the rate for it
