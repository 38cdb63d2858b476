id: ball_in_cup_catch/relu/seed4
task: ball_in_cup_catch
condition: relu
seed: 4
pretraining: "none"
