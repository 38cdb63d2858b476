# experiment_node parameters (private). Defaults in code; these are they. launch/experiment.launch
# sets run_dir, task, seed, epochs, batch, lr, hidden, activation and stop_recorders from its args.
run_dir: /tmp/ntk_sac_experiment    # critic_init.safetensors, the pretrained critic, heatmap and summary.yaml go here
task: ""                            # task of the run (required): the initial critic's dimensions and the pretraining preset
seed: 0                             # seed of the initial critic and of the pretraining
hidden: [1024, 1024]                # the initial critic's hidden widths (the agents' `hidden`)
activation: relu                    # relu | tanh, of the initial critic
# Pretraining request (ntk_sac/PretrainCritic): 0 leaves a field to the task preset
# config/tasks/<task>.yaml, else the default (the service's rule: explicit over preset over default).
a: 0.0                              # coefficient of the diagonal term of J_SUR
b: 0.0                              # coefficient of the off-diagonal term
mu: 0.0                             # smoothing of the zeroth-order gradient estimate
lr: 0.0                             # SGD learning rate lambda of Algorithm 1
epochs: 0                           # pretraining epochs over the experience
batch: 0                            # (s, a, s', a') pairs per pretraining step
num_u: 0                            # U draws averaged per step
# The graph it drives (names resolved in the node's namespace).
collect_ns: collect                 # namespace of the collection: its sim's get_task_info and its `record` node
pretrain_service: pretrain/pretrain_critic  # the pretraining service
pretrained_ns: pretrained           # namespace of the agent trained from the pretrained critic (agent/load_critic, record)
random_ns: random                   # namespace of the agent trained from critic_init.safetensors
pretrained_dir: ""                  # run directory of the pretrained agent (its eval.csv, stats bags); "": <run_dir>/sac_pretrained
random_dir: ""                      # run directory of the other agent; "": <run_dir>/sac_random
timeout: 0.0                        # seconds the two trainings may take; 0: no limit
stop_recorders: true                # stop each rosbag record once its part is done, so its bag is closed and complete
