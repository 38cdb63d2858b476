# Figure 2/12 analogue on two more tasks where SAC makes progress within 100k steps
# (ball_in_cup_catch, walker_run: pytorch_sac reaches about 970 and 280 there at 100k): ReLU and
# Tanh critics, from their random initialisation and pretrained with Algorithm 1 (the task presets'
# a, b and mu, Table A.1), each activation at the largest measured step size that stays finite and
# moves its kernel (ReLU 3e-9, 100 episodes, 20 epochs as in fig2_cartpole_swingup; Tanh 1e-8, 20
# episodes, 100 epochs as the main job, docs/results/main_job.md). 256 x 256 actor and critic (the
# paper: 1024 x 3), batch 256, 100k steps, 5 seeds, the NTK monitored every 5000 updates.
name: fig2_more_tasks
tasks: [ball_in_cup_catch, walker_run]
seeds: 5
steps: 100000
settings:
  hidden: [256, 256]
  batch_size: 256
  eval_every: 10000
  eval_episodes: 10
  ntk_every: 5000
baseline: relu
thresholds: {ball_in_cup_catch: 800, walker_run: 200}
conditions:
  relu: {}
  relu_pretrained:
    pretrain: {episodes: 100, epochs: 20, lr: 3.0e-9}
  tanh:
    activation: tanh
  tanh_pretrained:
    activation: tanh
    pretrain: {episodes: 20, epochs: 100, lr: 1.0e-8}
