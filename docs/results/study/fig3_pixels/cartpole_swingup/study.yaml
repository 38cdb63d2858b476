# Figure 3 analogue on cartpole_swingup from pixels: SAC+AE (pytorch_sac_ae's agent and defaults:
# 84x84 RGB, frame stack 3, 1024 x 2 heads, batch 128, decoder on) from its random initialisation
# and with its whole critic, encoder included, pretrained by Algorithm 1 at the paper's pixel values
# (mu 1e-4, a = b = 1). The paper gives no step size for pixels: lr 1e-10 is the largest the scan in
# ../lr_scan kept finite over 10 epochs (1e-9 and above diverge within five steps); like every step
# size tried, it shrinks the kernel (mean diagonal 219 -> 26) towards a constant one (ratio 0.90 ->
# 0.99) rather than strengthening its diagonal. 10 random episodes (1250 transitions), 10 epochs.
# 12500 agent steps at action repeat 8 are 100k environment steps; 2 seeds (the issue's minimum,
# the paper: 5). Checkpoints every 1250 steps so that a run cut off resumes with little lost; the
# NTK of Q1 (encoder included) on a probe of 64 frame stacks every 1250 updates.
name: fig3_cartpole_swingup
tasks: [cartpole_swingup]
seeds: 2
steps: 12500
settings:
  pixels: true
  eval_every: 1250
  eval_episodes: 10
  log_every: 250
  checkpoint_every: 1250
  ntk_every: 1250
baseline: sac_ae
thresholds: {cartpole_swingup: 300}
conditions:
  sac_ae: {}
  sac_ae_pretrained:
    pretrain: {episodes: 10, epochs: 10, lr: 1.0e-10, a: 1, b: 1, mu: 1.0e-4, batch: 128}
