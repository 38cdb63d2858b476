id: ball_in_cup_catch/tanh/seed3
task: ball_in_cup_catch
condition: tanh
seed: 3
pretraining: "none"
