id: cartpole_swingup/relu/seed1
task: cartpole_swingup
condition: relu
seed: 1
pretraining: "none"
