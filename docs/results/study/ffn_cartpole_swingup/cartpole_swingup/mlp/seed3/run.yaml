id: cartpole_swingup/mlp/seed3
task: cartpole_swingup
condition: mlp
seed: 3
pretraining: "none"
