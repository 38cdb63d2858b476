id: cartpole_swingup/relu/seed5
task: cartpole_swingup
condition: relu
seed: 5
pretraining: "none"
