id: cartpole_swingup/tanh/seed3
task: cartpole_swingup
condition: tanh
seed: 3
pretraining: "none"
