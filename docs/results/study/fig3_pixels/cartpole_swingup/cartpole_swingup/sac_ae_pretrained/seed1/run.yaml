id: cartpole_swingup/sac_ae_pretrained/seed1
task: cartpole_swingup
condition: sac_ae_pretrained
seed: 1
pretraining: "episodes 10, epochs 10, lr 1e-10, a 1, b 1, mu 0.0001, batch 128, num_u preset"
