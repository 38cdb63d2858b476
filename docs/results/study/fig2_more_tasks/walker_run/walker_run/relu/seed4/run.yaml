id: walker_run/relu/seed4
task: walker_run
condition: relu
seed: 4
pretraining: "none"
