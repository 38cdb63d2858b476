id: walker_run/tanh/seed3
task: walker_run
condition: tanh
seed: 3
pretraining: "none"
