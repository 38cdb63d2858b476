# The second step-size scan on walker_run (its preset: a = 1, b = 10, mu 1e-5): in the first scan
# (../lr_scan) a ReLU critic diverged in epoch 1 at lr 3e-9 and Tanh critics were unstable (the
# objective negative, the kernel jumping) at 1e-8 and 3e-9. Smaller steps, the same pretraining
# otherwise; 256 x 256 critics.
name: fig2_walker_lr_scan
tasks: [walker_run]
seeds: 1
steps: 1000
settings:
  hidden: [256, 256]
  batch_size: 256
  eval_every: 1000
  eval_episodes: 1
  ntk_every: 0
baseline: relu_1e-11
conditions:
  relu_1e-11:
    pretrain: {episodes: 100, epochs: 20, lr: 1.0e-11}
  relu_1e-12:
    pretrain: {episodes: 100, epochs: 20, lr: 1.0e-12}
  relu_1e-13:
    pretrain: {episodes: 100, epochs: 20, lr: 1.0e-13}
  tanh_1e-9:
    activation: tanh
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-9}
  tanh_1e-10:
    activation: tanh
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-10}
