# Figure 2/12 analogue on cartpole_swingup: ReLU and Tanh critics, from their random
# initialisation and pretrained with Algorithm 1 (a = b = 1 and mu from the task preset, Table
# A.1; lr 3e-9 because the preset's 1e-6 diverges, and 20 epochs instead of 100 for this 2-core
# machine), 256 x 256 actor and critic (the paper: 1024 x 3), batch 256, 100k steps, 5 seeds.
name: fig2_cartpole_swingup
tasks: [cartpole_swingup]
seeds: 5
steps: 100000
settings:
  hidden: [256, 256]
  batch_size: 256
  eval_every: 10000
  eval_episodes: 10
baseline: relu
thresholds: {cartpole_swingup: 600}
conditions:
  relu: {}
  relu_pretrained:
    pretrain: {episodes: 100, epochs: 20, lr: 3.0e-9}
  tanh:
    activation: tanh
  tanh_pretrained:
    activation: tanh
    pretrain: {episodes: 100, epochs: 20, lr: 3.0e-9}
