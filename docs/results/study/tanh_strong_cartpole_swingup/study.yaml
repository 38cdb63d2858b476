# Tanh critics on cartpole_swingup, from their random initialisation and pretrained with the main
# job's setting, which visibly conditions the kernel (a = b = 1 and mu from the task preset, 20
# random episodes, 100 epochs at lr 1e-8: NTK ratio about 0.41 -> 0.14 on a random probe; the
# preset's lr 1e-6 diverges, 3e-8 saturates the Tanh units). 256 x 256 actor and critic (the
# paper: 1024 x 3), batch 256, 100k steps, 5 seeds, the NTK monitored every 5000 updates.
name: tanh_strong_cartpole_swingup
tasks: [cartpole_swingup]
seeds: 5
steps: 100000
settings:
  hidden: [256, 256]
  activation: tanh
  batch_size: 256
  eval_every: 10000
  eval_episodes: 10
  ntk_every: 5000
baseline: tanh
thresholds: {cartpole_swingup: 600}
conditions:
  tanh: {}
  tanh_pretrained:
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-8}
