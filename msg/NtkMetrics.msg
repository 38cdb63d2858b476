# Metrics of an empirical NTK K_ij = grad Q(x_i) . grad Q(x_j) on a probe batch (as `ntk_sac ntk`).
uint32 n                  # probe pairs
float64 mean_diagonal     # mean K_ii
float64 mean_abs_offdiagonal  # mean |K_ij|, i != j
float64 ratio             # mean_abs_offdiagonal / mean_diagonal: smaller = stronger diagonal
float64 condition_fraction    # fraction of rows meeting Theorem 1's condition (7)
float64 effective_rank
