id: ball_in_cup_catch/relu_pretrained/seed5
task: ball_in_cup_catch
condition: relu_pretrained
seed: 5
pretraining: "episodes 100, epochs 20, lr 3e-09, a preset, b preset, mu preset, batch preset, num_u preset"
