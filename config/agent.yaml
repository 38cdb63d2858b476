# agent_node parameters (private). Defaults in code; SAC defaults are pytorch_sac's (sac/config.h).
seed: 1                    # agent seed (networks, exploration, replay sampling)
steps: 0                   # training environment steps; 0: unlimited
eval_every: 10000          # evaluate after the training episode reaching each multiple of this
eval_episodes: 10          # deterministic (tanh(mu)) evaluation episodes; 0: none
out_dir: ""                # eval.csv, episodes.csv, checkpoint.safetensors, critic.safetensors; "": no files
critic_init: ""            # pretrained critic (safetensors) for both critics and the target
autostart: true            # false: wait for ~start or ~load_critic before acting
checkpoint_every: 0        # steps between checkpoints; 0: at the end and on shutdown (SIGINT) only
checkpoint_replay: true    # include the replay buffer in checkpoint.safetensors
stats_every: 1000          # steps between train_stats messages; 0: none
threads: 0                 # compute threads; 0: 2 for widths >= 256 (and 2+ cores), else 1
shutdown_when_done: true   # shut down when `steps` are done and evaluated
# SAC (pytorch_sac's config/agent/sac.yaml)
hidden: [1024, 1024]       # actor and critic hidden widths
activation: relu           # relu | tanh
batch_size: 1024
discount: 0.99
init_temperature: 0.1
learnable_temperature: true
actor_lr: 1.0e-4
critic_lr: 1.0e-4
alpha_lr: 1.0e-4
critic_tau: 0.005
actor_update_frequency: 1
critic_target_update_frequency: 2
replay_capacity: 1000000   # transitions
num_seed_steps: 5000       # uniform random actions and no updates before this step
parallel_critics: true     # with threads >= 2: the two critics on one thread each (faster at every width)
