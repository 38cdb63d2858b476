id: ball_in_cup_catch/tanh/seed5
task: ball_in_cup_catch
condition: tanh
seed: 5
pretraining: "none"
