task: cartpole_swingup  # task name (`ntk_sac tasks`); agent_node: the simulator's task
action_repeat: 8  # control steps per agent step (rewards summed); 0: 1 for state runs, the task's PlaNet value for pixel runs (pixels.action_repeat in config/tasks/<task>.yaml); agent_node: the simulator's
steps: 12500  # training environment steps (agent steps) in all
seed: 1  # seed of the networks, the replay sampling, the policy noise and the episodes
out: /work/runs/fig3_cartpole/cartpole_swingup/sac_ae/seed1/train  # run directory: config.yaml, CSVs, checkpoints; a run there is resumed
critic_init: ""  # double critic (safetensors) both critics and the target start from (a pixel run: a pixel critic, encoder included, whose convolutions the actor shares); empty: the agent's own random initialisation (only read when a run starts)
eval_every: 1250  # evaluate after the training episode in which the step count reaches a multiple of this (and at the end)
eval_episodes: 10  # deterministic episodes per evaluation (0: none)
checkpoint_every: 1250  # training steps between checkpoints (also at the end and on SIGINT)
checkpoint_replay: true  # store the replay buffer in checkpoints (false: smaller files, no resume)
log_every: 250  # training steps between train.csv rows (and train_stats messages)
ntk_every: 1250  # updates between rows of ntk.csv, the critic's NTK and TD interference on a fixed probe (0: no monitoring)
ntk_probe: 64  # transitions of the NTK probe, drawn from the replay buffer when the first update is due
progress_seconds: 6e+01  # seconds between progress lines
threads: 1  # GEMM threads; 0: 2 for widths >= 256 on two cores or more, else 1
hidden: 1024,1024  # hidden widths of actor and critic, e.g. 1024,1024
activation: relu  # hidden activation of actor and critic: relu or tanh
critic_features: none  # first layer of each critic head on concat(obs, action): none (Linear), lff (learned Fourier features sin(pi (W x + c)), FFN) or rff (the same with W frozen)
fourier_scale: auto  # the critic's Fourier features draw W ~ N(0, (scale / inputs)^2); auto: FFN's scale for the task (fourier.scale in config/tasks/<task>.yaml)
fourier_width: 0  # Fourier features of each critic head; 0: 40 x (obs + action dims), FFN's
actor_features: none  # first layer of the actor on obs: none, lff or rff (as critic_features)
actor_fourier_scale: auto  # scale of the actor's Fourier features; auto: fourier_scale's
actor_fourier_width: 0  # Fourier features of the actor; 0: 40 x obs dims, FFN's
log_std_min: -5  # lower bound of the actor's log standard deviation
log_std_max: 2  # upper bound of the actor's log standard deviation
batch_size: 1024  # transitions per update
discount: 0.99  # discount factor gamma
init_temperature: 0.1  # initial alpha
learnable_temperature: true  # learn alpha (false: alpha stays init_temperature)
target_entropy: auto  # target entropy of the temperature loss; auto: -|A|
actor_lr: 0.0001  # actor learning rate (Adam)
critic_lr: 0.0001  # critic learning rate (Adam)
alpha_lr: 0.0001  # temperature learning rate (Adam)
actor_betas: 0.9,0.999  # actor Adam betas
critic_betas: 0.9,0.999  # critic Adam betas
alpha_betas: 0.9,0.999  # temperature Adam betas
critic_tau: 0.005  # soft target update coefficient
actor_update_frequency: 1  # updates per actor and temperature update
critic_target_update_frequency: 2  # updates per soft target update
replay_capacity: 1000000  # replay buffer capacity in transitions
num_seed_steps: 5000  # uniform random actions and no updates for this many first steps
parallel_critics: true  # with 2+ threads, Q1 and Q2 on one thread each (false: one after the other on all threads)
pixels: true  # train SAC+AE from frames of the task's camera (pytorch_sac_ae) instead of the state
image_size: 84  # pixels: square RGB frames of this many pixels a side
frame_stack: 3  # pixels: frames stacked along the channels per observation
decoder: pixel  # pixels: pixel (SAC+AE: the decoder's reconstruction loss trains the encoder too) or none (pixel SAC without it)
pixel_hidden: 1024,1024  # pixels: hidden widths of the actor trunk and of each Q head
pixel_feature_dim: 50  # pixels: the encoder's output features (fc, LayerNorm, tanh)
pixel_batch_size: 128  # pixels: transitions per update
pixel_actor_lr: 0.001  # pixels: actor learning rate (Adam)
pixel_critic_lr: 0.001  # pixels: learning rate of the critic and its encoder (Adam)
pixel_encoder_lr: 0.001  # pixels: learning rate of the encoder's reconstruction step (Adam)
pixel_decoder_lr: 0.001  # pixels: decoder learning rate (Adam)
pixel_alpha_lr: 0.0001  # pixels: temperature learning rate (Adam)
pixel_actor_beta1: 0.9  # pixels: actor Adam beta1 (beta2 0.999)
pixel_critic_beta1: 0.9  # pixels: critic and encoder Adam beta1 (beta2 0.999)
pixel_alpha_beta1: 0.5  # pixels: temperature Adam beta1 (beta2 0.999)
pixel_critic_tau: 0.01  # pixels: soft target update coefficient of the Q heads
pixel_encoder_tau: 0.05  # pixels: soft target update coefficient of the encoder
pixel_actor_update_frequency: 2  # pixels: updates per actor and temperature update
pixel_target_update_frequency: 2  # pixels: updates per soft target update
decoder_update_frequency: 1  # pixels: updates per decoder update
decoder_latent_lambda: 1e-06  # pixels: weight of the latent L2 penalty mean(|h|^2 / 2)
decoder_weight_decay: 1e-07  # pixels: the decoder Adam's weight decay
pixel_log_std_min: -1e+01  # pixels: lower bound of the actor's log standard deviation
pixel_log_std_max: 2  # pixels: upper bound of the actor's log standard deviation
pixel_replay_capacity: 100000  # pixels: frames the replay buffer keeps (each stored once, 8-bit)
pixel_init_steps: 1000  # pixels: uniform random actions and no updates for this many steps
