id: cartpole_swingup/sac_ae/seed1
task: cartpole_swingup
condition: sac_ae
seed: 1
pretraining: "none"
