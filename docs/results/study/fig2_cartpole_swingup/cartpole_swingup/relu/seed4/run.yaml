id: cartpole_swingup/relu/seed4
task: cartpole_swingup
condition: relu
seed: 4
pretraining: "none"
