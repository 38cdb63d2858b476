id: walker_run/relu_pretrained/seed4
task: walker_run
condition: relu_pretrained
seed: 4
pretraining: "episodes 100, epochs 20, lr 1e-11, a preset, b preset, mu preset, batch preset, num_u preset"
