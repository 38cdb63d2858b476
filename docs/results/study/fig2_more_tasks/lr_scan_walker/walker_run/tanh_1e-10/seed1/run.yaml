id: walker_run/tanh_1e-10/seed1
task: walker_run
condition: tanh_1e-10
seed: 1
pretraining: "episodes 20, epochs 100, lr 1e-10, a preset, b preset, mu preset, batch preset, num_u preset"
