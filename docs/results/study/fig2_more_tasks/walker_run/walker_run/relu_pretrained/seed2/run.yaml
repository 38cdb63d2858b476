id: walker_run/relu_pretrained/seed2
task: walker_run
condition: relu_pretrained
seed: 2
pretraining: "episodes 100, epochs 20, lr 1e-11, a preset, b preset, mu preset, batch preset, num_u preset"
