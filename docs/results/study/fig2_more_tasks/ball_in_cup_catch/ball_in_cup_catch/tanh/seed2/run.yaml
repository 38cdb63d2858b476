id: ball_in_cup_catch/tanh/seed2
task: ball_in_cup_catch
condition: tanh
seed: 2
pretraining: "none"
