# The pixel run both agent_node and `ntk_sac train --pixels` make in pixel_agent.test: cartpole_balance
# from 16x16 frames at action repeat 8 (episodes of 125 agent steps), tiny networks, two whole
# training episodes and one cut, an evaluation after each.
pixels: true
image_size: 16
seed: 5
steps: 300
eval_every: 125
eval_episodes: 1
log_every: 25
checkpoint_every: 1000
threads: 1
pixel_hidden: [16]
pixel_feature_dim: 8
pixel_batch_size: 8
pixel_replay_capacity: 1000
pixel_init_steps: 40
