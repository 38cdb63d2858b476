id: walker_run/tanh_3e-9/seed1
task: walker_run
condition: tanh_3e-9
seed: 1
pretraining: "episodes 20, epochs 100, lr 3e-09, a preset, b preset, mu preset, batch preset, num_u preset"
