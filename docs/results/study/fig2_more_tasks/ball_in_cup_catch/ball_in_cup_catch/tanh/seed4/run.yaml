id: ball_in_cup_catch/tanh/seed4
task: ball_in_cup_catch
condition: tanh
seed: 4
pretraining: "none"
