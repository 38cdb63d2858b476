# pretrain_node parameters (private). Defaults in code. The objective's numbers (a, b, mu, lr,
# epochs, batch, num_u) come from each request, else from the task preset config/tasks/<task>.yaml.
output_dir: ""             # every checkpoint and heatmap is written inside it (atomically: a link there is replaced, not followed); "" in this file means the default, $ROS_HOME/ntk_sac/pretrain
hidden: [1024, 1024]       # critic hidden widths when a request gives none
activation: relu           # relu | tanh, when a request gives none
objective: surrogate       # surrogate (J_SUR, Eq. 12) | exact (Eq. 9)
precision: auto            # auto (double when mu < 1e-4) | float | double
probe_n: 64                # state-action pairs of the NTK probe batch (metrics before/after)
probe_seed: 0              # the probe is sampled with this seed across the whole experience; -1: the first probe_n (consecutive steps of one episode)
buffer_capacity: 1000000   # transitions buffered from `transition` (for requests without bags); also the subscriber's queue, so a fast replay loses nothing
config_dir: ""             # directory of tasks/<task>.yaml presets (must have tasks/); "": the package's config/
