name: ffn_lr2_cartpole
tasks: [cartpole_swingup]
seeds: 1
steps: 1000
settings:
  batch_size: 256
  eval_every: 1000
  eval_episodes: 1
  ntk_every: 0
  fourier_scale: 3.0e-3
baseline: mlp_1e-9
conditions:
  mlp_1e-9:
    hidden: [256, 256, 256]
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-9}
  ffn_1e-9:
    hidden: [256, 256]
    critic_features: lff
    actor_features: lff
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-9}
  ffn_1e-10:
    hidden: [256, 256]
    critic_features: lff
    actor_features: lff
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-10}
  ffn_1e-11:
    hidden: [256, 256]
    critic_features: lff
    actor_features: lff
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-11}
