# Figure 2/12 analogue on walker_run (pytorch_sac reaches about 280 there at 100k steps): ReLU and
# Tanh critics, from their random initialisation and pretrained with Algorithm 1 (the task preset's
# a = 1, b = 10, mu 1e-5; Table A.1), each at the largest step size the scans in ../lr_scan and
# ../lr_scan_walker found finite and steady on this task: ReLU 1e-11 (100 episodes, 20 epochs; 3e-9
# diverged in epoch 1), Tanh 1e-9 (20 episodes, 100 epochs; at 1e-8 and 3e-9 the objective and the
# kernel jumped from epoch to epoch). With b = 10 neither strengthens the diagonal: ReLU's kernel
# shrinks (mean diagonal 354 -> 26) at a slightly larger ratio (0.25 -> 0.28), Tanh's ratio grows
# (0.31 -> 0.40). 256 x 256 actor and critic (the paper: 1024 x 3), batch 256, 100k steps, 5 seeds,
# the NTK monitored every 5000 updates.
name: fig2_walker_run
tasks: [walker_run]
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
thresholds: {walker_run: 200}
conditions:
  relu: {}
  relu_pretrained:
    pretrain: {episodes: 100, epochs: 20, lr: 1.0e-11}
  tanh:
    activation: tanh
  tanh_pretrained:
    activation: tanh
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-9}
