id: ball_in_cup_catch/tanh/seed1
task: ball_in_cup_catch
condition: tanh
seed: 1
pretraining: "none"
