id: cartpole_swingup/tanh/seed4
task: cartpole_swingup
condition: tanh
seed: 4
pretraining: "none"
