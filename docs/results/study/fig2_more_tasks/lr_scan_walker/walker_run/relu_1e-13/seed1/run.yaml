id: walker_run/relu_1e-13/seed1
task: walker_run
condition: relu_1e-13
seed: 1
pretraining: "episodes 100, epochs 20, lr 1e-13, a preset, b preset, mu preset, batch preset, num_u preset"
