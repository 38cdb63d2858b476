id: cartpole_swingup/tanh_pretrained/seed5
task: cartpole_swingup
condition: tanh_pretrained
seed: 5
pretraining: "episodes 100, epochs 20, lr 3e-09, a preset, b preset, mu preset, batch preset, num_u preset"
