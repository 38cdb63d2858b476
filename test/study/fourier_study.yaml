# A small Fourier-feature study for the test suite (test/cli/test_fourier_study.sh): FFN's
# learned Fourier features alone and pretrained, one seed on one task, tiny networks. cartpole has
# no FFN scale preset, so the scale is given. The full-size study: docs/results/study/ffn_hopper_hop.
name: fourier_small
tasks: [cartpole_balance]
seeds: [1]
steps: 2000
settings:
  hidden: [32, 32]
  batch_size: 32
  num_seed_steps: 500
  eval_every: 1000
  eval_episodes: 1
  log_every: 250
  ntk_every: 500
  critic_features: lff
  actor_features: lff
  fourier_scale: 0.01
  fourier_width: 40
baseline: ffn
conditions:
  ffn: {}
  ffn_pretrained:
    pretrain: {episodes: 2, epochs: 2, lr: 1.0e-8, batch: 256}
