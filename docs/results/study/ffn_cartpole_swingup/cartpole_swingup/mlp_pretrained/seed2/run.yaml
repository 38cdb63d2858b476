id: cartpole_swingup/mlp_pretrained/seed2
task: cartpole_swingup
condition: mlp_pretrained
seed: 2
pretraining: "episodes 20, epochs 100, lr 1e-09, a preset, b preset, mu preset, batch preset, num_u preset"
