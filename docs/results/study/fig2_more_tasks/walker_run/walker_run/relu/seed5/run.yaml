id: walker_run/relu/seed5
task: walker_run
condition: relu
seed: 5
pretraining: "none"
