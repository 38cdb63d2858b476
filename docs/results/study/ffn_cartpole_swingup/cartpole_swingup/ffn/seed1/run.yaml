id: cartpole_swingup/ffn/seed1
task: cartpole_swingup
condition: ffn
seed: 1
pretraining: "none"
