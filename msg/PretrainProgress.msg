# Progress of a running pretraining (pretrain_node's topic `pretrain_progress`): first the "before"
# message (epoch 0: the initial critic's NTK on the probe batch; objective 0, no batch has run),
# then one per finished epoch.
std_msgs/Header header
uint32 epoch              # epochs finished (0: the "before" message)
uint32 epochs             # epochs requested
float64 objective         # J_SUR of the epoch (mean over its batches); 0 in the "before" message
float64 mean_diagonal     # NTK mean diagonal on the fixed probe batch
float64 mean_abs_offdiagonal
float64 elapsed           # wall seconds since the request started
