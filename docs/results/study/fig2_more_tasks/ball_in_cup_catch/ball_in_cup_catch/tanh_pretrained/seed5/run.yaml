id: ball_in_cup_catch/tanh_pretrained/seed5
task: ball_in_cup_catch
condition: tanh_pretrained
seed: 5
pretraining: "episodes 20, epochs 100, lr 1e-08, a preset, b preset, mu preset, batch preset, num_u preset"
