id: cartpole_swingup/ffn/seed3
task: cartpole_swingup
condition: ffn
seed: 3
pretraining: "none"
