id: cartpole_swingup/ab_1/seed5
task: cartpole_swingup
condition: ab_1
seed: 5
pretraining: "episodes 100, epochs 20, lr 3e-10, a 1, b 1, mu preset, batch preset, num_u preset"
