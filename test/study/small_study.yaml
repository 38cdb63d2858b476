# A small study for the test suite (test/cli/test_study.sh): 2 conditions x 2 seeds on one task,
# a few thousand steps of tiny networks. Real studies: docs/studies.md.
name: small
tasks: [cartpole_balance]
seeds: [1, 2]
steps: 2500
settings:
  hidden: [32, 32]
  batch_size: 32
  num_seed_steps: 500
  eval_every: 1000
  eval_episodes: 2
  log_every: 250
  ntk_every: 500
baseline: random_init
pairs: [[pretrained, random_init]]  # the baseline's difference again, as a pair: the same numbers
conditions:
  random_init: {}
  pretrained:
    pretrain: {episodes: 2, epochs: 2, lr: 1.0e-8, batch: 256}
