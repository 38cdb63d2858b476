id: cartpole_swingup/sac_ae/seed2
task: cartpole_swingup
condition: sac_ae
seed: 2
pretraining: "none"
