id: cartpole_swingup/ffn_pretrained/seed2
task: cartpole_swingup
condition: ffn_pretrained
seed: 2
pretraining: "episodes 20, epochs 100, lr 3e-10, a preset, b preset, mu preset, batch preset, num_u preset"
