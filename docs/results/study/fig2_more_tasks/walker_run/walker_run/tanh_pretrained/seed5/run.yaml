id: walker_run/tanh_pretrained/seed5
task: walker_run
condition: tanh_pretrained
seed: 5
pretraining: "episodes 20, epochs 100, lr 1e-09, a preset, b preset, mu preset, batch preset, num_u preset"
