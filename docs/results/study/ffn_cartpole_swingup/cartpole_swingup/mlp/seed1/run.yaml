id: cartpole_swingup/mlp/seed1
task: cartpole_swingup
condition: mlp
seed: 1
pretraining: "none"
