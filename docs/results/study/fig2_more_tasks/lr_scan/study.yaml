# The step sizes of fig2_more_tasks checked on its tasks before the study: each condition is only
# the study's pretraining (and 1000 steps of training, to make it a run), so its pretrain.json
# says whether Algorithm 1 stays finite and how far it moves the kernel on ball_in_cup_catch and
# walker_run (presets: a = b = 1, mu 1e-4 and a = 1, b = 10, mu 1e-5). 256 x 256 critics.
name: fig2_more_tasks_lr_scan
tasks: [ball_in_cup_catch, walker_run]
seeds: 1
steps: 1000
settings:
  hidden: [256, 256]
  batch_size: 256
  eval_every: 1000
  eval_episodes: 1
  ntk_every: 0
baseline: relu_3e-9
conditions:
  relu_3e-9:
    pretrain: {episodes: 100, epochs: 20, lr: 3.0e-9}
  tanh_1e-8:
    activation: tanh
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-8}
  tanh_3e-9:
    activation: tanh
    pretrain: {episodes: 20, epochs: 100, lr: 3.0e-9}
