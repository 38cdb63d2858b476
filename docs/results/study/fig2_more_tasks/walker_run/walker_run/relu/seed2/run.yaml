id: walker_run/relu/seed2
task: walker_run
condition: relu
seed: 2
pretraining: "none"
