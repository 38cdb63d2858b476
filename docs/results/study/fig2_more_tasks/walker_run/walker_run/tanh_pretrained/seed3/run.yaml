id: walker_run/tanh_pretrained/seed3
task: walker_run
condition: tanh_pretrained
seed: 3
pretraining: "episodes 20, epochs 100, lr 1e-09, a preset, b preset, mu preset, batch preset, num_u preset"
