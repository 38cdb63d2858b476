id: cartpole_swingup/ab_0.01/seed5
task: cartpole_swingup
condition: ab_0.01
seed: 5
pretraining: "episodes 100, epochs 20, lr 3e-10, a 0.01, b 1, mu preset, batch preset, num_u preset"
