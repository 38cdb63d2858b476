# The paper's Figures 6 and 7 at this machine's scale, on cartpole_swingup: FFN's learned Fourier
# features (Yang, Ajay and Agrawal, ICLR 2022; geyang/ffn) in the critic and the actor, against
# FFN's MLP baseline (three hidden layers), each from its random initialisation and pretrained with
# Algorithm 1 (a = b = 1 and mu from the task preset; 20 random episodes, 100 epochs). 256-wide
# hidden layers (FFN: 1024), FFN's feature widths (40 per input: 240 on obs 5 + action 1 for the
# critic, 200 for the actor), scale 3e-3 (FFN's choice for the other low-dimensional tasks,
# acrobot_swingup and hopper_hop; FFN has none for cartpole), batch 256, 100k steps, 3 seeds, the
# NTK monitored every 5000 updates. The step sizes were measured on seed 1 (docs/results/study/
# README.md): the largest tried that stays finite for 100 epochs, 1e-9 for the MLP (3e-9 diverged
# at epoch 76) and 3e-10 for FFN (1e-9 diverged at epoch 59; 1e-10 left the kernel as it was).
name: ffn_cartpole_swingup
tasks: [cartpole_swingup]
seeds: 3
steps: 100000
settings:
  batch_size: 256
  eval_every: 10000
  eval_episodes: 10
  ntk_every: 5000
  fourier_scale: 3.0e-3
baseline: mlp
pairs: [[ffn_pretrained, ffn]]  # Figure 7: FFN with and without pretraining
thresholds: {cartpole_swingup: 600}
conditions:
  mlp:
    hidden: [256, 256, 256]
  mlp_pretrained:
    hidden: [256, 256, 256]
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-9}
  ffn:
    hidden: [256, 256]
    critic_features: lff
    actor_features: lff
  ffn_pretrained:
    hidden: [256, 256]
    critic_features: lff
    actor_features: lff
    pretrain: {episodes: 20, epochs: 100, lr: 3.0e-10}
