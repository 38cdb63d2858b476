# Figure 8 analogue on cartpole_swingup: the ratio a/b of the pretraining objective J_SUR (Eq. 12)
# at 1/100, 1 and 100, everything else the same (the experience, mu, lr, epochs and the initial
# critic of each seed), ReLU 256 x 256 actor and critic (the paper: 1024 x 3), batch 256, 100k
# steps, 5 seeds. The paper's pairs (a, b) = (1, 100) and (100, 1) at its lr diverge here within
# the first epoch, so the ratio is set with the larger coefficient at 1: (0.01, 1) and (1, 0.01).
# lr 3e-10: a/b = 100 makes the objective grow the kernel exponentially and diverges within 20
# epochs at lr 1e-9 (epoch 10) and 3e-9 (epoch 4); 3e-10 is finite for all three ratios.
name: fig8_ab_cartpole_swingup
tasks: [cartpole_swingup]
seeds: 5
steps: 100000
settings:
  hidden: [256, 256]
  batch_size: 256
  eval_every: 10000
  eval_episodes: 10
  ntk_every: 5000
baseline: ab_1
thresholds: {cartpole_swingup: 600}
conditions:
  ab_0.01:
    pretrain: {episodes: 100, epochs: 20, lr: 3.0e-10, a: 0.01, b: 1}
  ab_1:
    pretrain: {episodes: 100, epochs: 20, lr: 3.0e-10, a: 1, b: 1}
  ab_100:
    pretrain: {episodes: 100, epochs: 20, lr: 3.0e-10, a: 1, b: 0.01}
