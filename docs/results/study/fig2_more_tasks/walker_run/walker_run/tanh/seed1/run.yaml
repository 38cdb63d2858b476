id: walker_run/tanh/seed1
task: walker_run
condition: tanh
seed: 1
pretraining: "none"
