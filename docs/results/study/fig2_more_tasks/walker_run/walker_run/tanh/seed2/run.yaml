id: walker_run/tanh/seed2
task: walker_run
condition: tanh
seed: 2
pretraining: "none"
