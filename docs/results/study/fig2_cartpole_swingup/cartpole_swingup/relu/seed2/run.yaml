id: cartpole_swingup/relu/seed2
task: cartpole_swingup
condition: relu
seed: 2
pretraining: "none"
