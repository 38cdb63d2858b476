id: ball_in_cup_catch/relu/seed2
task: ball_in_cup_catch
condition: relu
seed: 2
pretraining: "none"
