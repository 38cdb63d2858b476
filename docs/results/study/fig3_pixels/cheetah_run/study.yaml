# Figure 3 analogue on cheetah_run from pixels, as ../cartpole_swingup/study.yaml: SAC+AE with its
# defaults, from its random initialisation and with its whole critic pretrained by Algorithm 1 at
# the paper's pixel values (mu 1e-4, a = b = 1) and the step size chosen on cartpole_swingup (the
# paper uses one set of pretraining values for every pixel task; not scanned on this task).
# 25000 agent steps at action repeat 4 (PlaNet's) are 100k environment steps; 2 seeds; the NTK
# monitored every 1250 updates.
name: fig3_cheetah_run
tasks: [cheetah_run]
seeds: 2
steps: 25000
settings:
  pixels: true
  eval_every: 2500
  eval_episodes: 10
  log_every: 500
  checkpoint_every: 1250
  ntk_every: 1250
baseline: sac_ae
conditions:
  sac_ae: {}
  sac_ae_pretrained:
    pretrain: {episodes: 10, epochs: 10, lr: 1.0e-10, a: 1, b: 1, mu: 1.0e-4, batch: 128}
