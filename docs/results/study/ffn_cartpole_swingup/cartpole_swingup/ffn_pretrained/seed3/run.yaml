id: cartpole_swingup/ffn_pretrained/seed3
task: cartpole_swingup
condition: ffn_pretrained
seed: 3
pretraining: "episodes 20, epochs 100, lr 3e-10, a preset, b preset, mu preset, batch preset, num_u preset"
