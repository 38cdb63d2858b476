id: cartpole_swingup/tanh/seed5
task: cartpole_swingup
condition: tanh
seed: 5
pretraining: "none"
