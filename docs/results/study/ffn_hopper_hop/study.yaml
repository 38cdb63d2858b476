# The paper's Figures 6 and 7 on hopper_hop, not run yet: FFN's learned Fourier features (Yang,
# Ajay and Agrawal, ICLR 2022; geyang/ffn) against the MLP, each from its random initialisation and
# pretrained with Algorithm 1 (the task preset, Table A.1: mu 1e-6, a = b = 1, lr 1e-6, 100
# epochs, on 100 random-policy episodes). As FFN: its MLP baseline has three hidden layers of 1024,
# FFN is the Fourier layer (40 features per input: 760 on obs 15 + action 4 for the critic, 600 on
# obs 15 for the actor; scale 3e-3 from config/tasks/hopper_hop.yaml) and two hidden layers,
# batch 1024 (pytorch_sac's). 300k steps and 3 seeds (FFN: 1M frames, 6 seeds in the paper's
# Figure 6); 10 evaluation episodes (FFN: 30). Run with
#   ntk_sac study run docs/results/study/ffn_hopper_hop/study.yaml --dir runs/ffn_hopper_hop --jobs 2
#   ntk_sac study report runs/ffn_hopper_hop
name: ffn_hopper_hop
tasks: [hopper_hop]
seeds: 3
steps: 300000
settings:
  batch_size: 1024
  eval_every: 10000
  eval_episodes: 10
baseline: mlp
conditions:
  mlp:
    hidden: [1024, 1024, 1024]
  mlp_pretrained:
    hidden: [1024, 1024, 1024]
    pretrain: {episodes: 100}
  ffn:
    hidden: [1024, 1024]
    critic_features: lff
    actor_features: lff
  ffn_pretrained:
    hidden: [1024, 1024]
    critic_features: lff
    actor_features: lff
    pretrain: {episodes: 100}
