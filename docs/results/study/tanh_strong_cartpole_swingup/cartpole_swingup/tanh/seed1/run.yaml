id: cartpole_swingup/tanh/seed1
task: cartpole_swingup
condition: tanh
seed: 1
pretraining: "none"
