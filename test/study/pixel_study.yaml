# A small pixel study for the test suite (test/cli/test_pixel_study.sh): SAC+AE from 24x24 frames
# from its random initialisation and with its pretrained critic (encoder included), one seed,
# tiny heads. The paper's Figure 3 is this with 84x84 frames, the paper's pretraining and 100k
# environment steps.
name: pixel_small
tasks: [cartpole_swingup]
seeds: [1]
steps: 60
settings:
  pixels: true
  image_size: 24
  pixel_hidden: [32, 32]
  pixel_batch_size: 8
  pixel_init_steps: 30
  pixel_replay_capacity: 500
  eval_every: 60
  eval_episodes: 1
baseline: sac_ae
conditions:
  sac_ae: {}
  sac_ae_pretrained:
    pretrain: {episodes: 1, epochs: 1, lr: 1.0e-8, batch: 32}
