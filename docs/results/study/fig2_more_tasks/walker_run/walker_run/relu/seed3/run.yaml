id: walker_run/relu/seed3
task: walker_run
condition: relu
seed: 3
pretraining: "none"
