# The critic's NTK during training (one ntk.csv row of the run directory): the NTK metrics of Q1
# on the run's fixed probe (ntk_probe.safetensors) and the TD interference of Bengio et al. (2020).
Header header
uint64 step                    # training steps so far
uint64 updates                 # updates of the critic so far (0: the critic the run starts from)
NtkMetrics metrics
float64 td_interference        # mean over pairs i != j of delta_i delta_j K_ij
float64 td_interference_ratio  # td_interference / mean_i delta_i^2 K_ii
