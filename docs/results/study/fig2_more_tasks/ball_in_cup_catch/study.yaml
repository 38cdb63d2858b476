# Figure 2/12 analogue on ball_in_cup_catch (pytorch_sac reaches about 970 there at 100k steps):
# ReLU and Tanh critics, from their random initialisation and pretrained with Algorithm 1 (the
# task preset's a = b = 1, mu 1e-4; Table A.1), each at the step size the scan in ../lr_scan
# measured on this task (ReLU 3e-9, 100 episodes, 20 epochs: mean diagonal x6, ratio 0.53 ->
# 0.43; Tanh 1e-8, 20 episodes, 100 epochs: x100, ratio 0.37 -> 0.30). 256 x 256 actor and critic
# (the paper: 1024 x 3), batch 256, 100k steps, 5 seeds, the NTK monitored every 5000 updates.
name: fig2_ball_in_cup_catch
tasks: [ball_in_cup_catch]
seeds: 5
steps: 100000
settings:
  hidden: [256, 256]
  batch_size: 256
  eval_every: 10000
  eval_episodes: 10
  ntk_every: 5000
baseline: relu
pairs: [[tanh_pretrained, tanh]]
thresholds: {ball_in_cup_catch: 800}
conditions:
  relu: {}
  relu_pretrained:
    pretrain: {episodes: 100, epochs: 20, lr: 3.0e-9}
  tanh:
    activation: tanh
  tanh_pretrained:
    activation: tanh
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-8}
