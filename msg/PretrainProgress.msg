# Progress of a running pretraining (pretrain_node's topic `pretrain_progress`, once per epoch).
std_msgs/Header header
uint32 epoch              # epochs finished
uint32 epochs             # epochs requested
float64 objective         # J_SUR of the epoch (mean over its batches)
float64 mean_diagonal     # NTK mean diagonal on the fixed probe batch
float64 mean_abs_offdiagonal
float64 elapsed           # wall seconds since the request started
