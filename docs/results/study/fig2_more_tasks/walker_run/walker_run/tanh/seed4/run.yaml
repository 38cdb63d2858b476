id: walker_run/tanh/seed4
task: walker_run
condition: tanh
seed: 4
pretraining: "none"
