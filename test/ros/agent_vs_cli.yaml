# The run both agent_node and `ntk_sac train` make in agent_vs_cli.test: tiny networks, two whole
# training episodes of cartpole_balance and one cut, an evaluation after each.
seed: 3
steps: 2200
hidden: [16, 16]
batch_size: 16
replay_capacity: 5000
num_seed_steps: 200
eval_every: 1000
eval_episodes: 2
log_every: 100
checkpoint_every: 1000
threads: 1
