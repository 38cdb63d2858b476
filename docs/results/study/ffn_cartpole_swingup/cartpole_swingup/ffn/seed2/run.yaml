id: cartpole_swingup/ffn/seed2
task: cartpole_swingup
condition: ffn
seed: 2
pretraining: "none"
