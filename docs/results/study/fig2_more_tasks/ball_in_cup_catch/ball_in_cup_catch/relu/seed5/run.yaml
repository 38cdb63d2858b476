id: ball_in_cup_catch/relu/seed5
task: ball_in_cup_catch
condition: relu
seed: 5
pretraining: "none"
