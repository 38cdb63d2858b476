id: cartpole_swingup/relu/seed3
task: cartpole_swingup
condition: relu
seed: 3
pretraining: "none"
