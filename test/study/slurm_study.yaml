# Two runs for the Slurm test (test/cli/test_slurm.sh): one condition, two seeds, tiny networks.
name: slurm
tasks: [cartpole_balance]
seeds: [1, 2]
steps: 1500
settings:
  hidden: [16, 16]
  batch_size: 16
  num_seed_steps: 500
  eval_every: 1000
  eval_episodes: 1
conditions:
  random_init: {}
