id: walker_run/relu_3e-9/seed1
task: walker_run
condition: relu_3e-9
seed: 1
pretraining: "episodes 100, epochs 20, lr 3e-09, a preset, b preset, mu preset, batch preset, num_u preset"
