id: ball_in_cup_catch/relu/seed1
task: ball_in_cup_catch
condition: relu
seed: 1
pretraining: "none"
