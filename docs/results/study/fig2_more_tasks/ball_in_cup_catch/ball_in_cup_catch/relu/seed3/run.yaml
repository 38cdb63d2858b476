id: ball_in_cup_catch/relu/seed3
task: ball_in_cup_catch
condition: relu
seed: 3
pretraining: "none"
