id: cartpole_swingup/tanh/seed2
task: cartpole_swingup
condition: tanh
seed: 2
pretraining: "none"
