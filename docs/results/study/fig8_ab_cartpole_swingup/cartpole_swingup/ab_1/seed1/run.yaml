id: cartpole_swingup/ab_1/seed1
task: cartpole_swingup
condition: ab_1
seed: 1
pretraining: "episodes 100, epochs 20, lr 3e-10, a 1, b 1, mu preset, batch preset, num_u preset"
