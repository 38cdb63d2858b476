id: walker_run/tanh/seed5
task: walker_run
condition: tanh
seed: 5
pretraining: "none"
