task: cartpole_swingup  # task name (`ntk_sac tasks`); agent_node: the simulator's task
action_repeat: 1  # control steps per agent step (rewards summed); agent_node: the simulator's
steps: 100000  # training environment steps (agent steps) in all
seed: 5  # seed of the networks, the replay sampling, the policy noise and the episodes
out: /work/runs/tanh_strong/cartpole_swingup/tanh_pretrained/seed5/train  # run directory: config.yaml, CSVs, checkpoints; a run there is resumed
critic_init: /work/runs/tanh_strong/cartpole_swingup/tanh_pretrained/seed5/critic_pretrained.safetensors  # double critic (safetensors) both critics and the target start from; empty: the agent's own random initialisation (only read when a run starts)
eval_every: 10000  # evaluate after the training episode in which the step count reaches a multiple of this (and at the end)
eval_episodes: 10  # deterministic episodes per evaluation (0: none)
checkpoint_every: 10000  # training steps between checkpoints (also at the end and on SIGINT)
checkpoint_replay: true  # store the replay buffer in checkpoints (false: smaller files, no resume)
log_every: 1000  # training steps between train.csv rows (and train_stats messages)
ntk_every: 5000  # updates between rows of ntk.csv, the critic's NTK and TD interference on a fixed probe (0: no monitoring)
ntk_probe: 64  # transitions of the NTK probe, drawn from the replay buffer when the first update is due
progress_seconds: 6e+01  # seconds between progress lines
threads: 1  # GEMM threads; 0: 2 for widths >= 256 on two cores or more, else 1
hidden: 256,256  # hidden widths of actor and critic, e.g. 1024,1024
activation: tanh  # hidden activation of actor and critic: relu or tanh
log_std_min: -5  # lower bound of the actor's log standard deviation
log_std_max: 2  # upper bound of the actor's log standard deviation
batch_size: 256  # transitions per update
discount: 0.99  # discount factor gamma
init_temperature: 0.1  # initial alpha
learnable_temperature: true  # learn alpha (false: alpha stays init_temperature)
target_entropy: auto  # target entropy of the temperature loss; auto: -|A|
actor_lr: 0.0001  # actor learning rate (Adam)
critic_lr: 0.0001  # critic learning rate (Adam)
alpha_lr: 0.0001  # temperature learning rate (Adam)
actor_betas: 0.9,0.999  # actor Adam betas
critic_betas: 0.9,0.999  # critic Adam betas
alpha_betas: 0.9,0.999  # temperature Adam betas
critic_tau: 0.005  # soft target update coefficient
actor_update_frequency: 1  # updates per actor and temperature update
critic_target_update_frequency: 2  # updates per soft target update
replay_capacity: 1000000  # replay buffer capacity in transitions
num_seed_steps: 5000  # uniform random actions and no updates for this many first steps
parallel_critics: true  # with 2+ threads, Q1 and Q2 on one thread each (false: one after the other on all threads)
