id: walker_run/relu/seed1
task: walker_run
condition: relu
seed: 1
pretraining: "none"
