id: walker_run/relu_1e-12/seed1
task: walker_run
condition: relu_1e-12
seed: 1
pretraining: "episodes 100, epochs 20, lr 1e-12, a preset, b preset, mu preset, batch preset, num_u preset"
