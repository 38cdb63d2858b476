id: cartpole_swingup/mlp/seed2
task: cartpole_swingup
condition: mlp
seed: 2
pretraining: "none"
