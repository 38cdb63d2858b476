// The empirical value NTK K_ij = grad_theta Q(x_i) . grad_theta Q(x_j) of one critic head, its
// metrics (Theorem 1's condition (7), effective rank) and its picture (a viridis heatmap).
#pragma once

#include <string>
#include <vector>

#include "ntk_sac/nn/network.h"
#include "ntk_sac/tasks/image.h"

namespace ntk_sac::pretrain {

/// Exact empirical NTK of `net` (scalar output) on the rows of x, without an n x P Jacobian: one
/// forward pass and one backward pass with output gradient 1 for every sample (not summed), then
/// per Linear layer K += (Delta Delta^T) o (H H^T + 1), per Fourier-feature layer the same with
/// Delta = dQ/dy o pi cos(pi z) (without H H^T when W is frozen, RFF), and per LayerNorm
/// K += (D o Xhat)(D o Xhat)^T + D D^T. Networks with other parameterised layers fall back to
/// ntk_naive(). Returns K in double whatever T is.
template <typename T>
nn::MatrixD ntk(nn::Network<T>& net, const nn::Matrix<T>& x);

/// Reference: the Gram matrix J J^T of per-sample gradients, one backward pass per sample.
template <typename T>
nn::MatrixD ntk_naive(nn::Network<T>& net, const nn::Matrix<T>& x);

/// Per-sample gradients as rows (n x P): for tests and the exact objective on small networks.
template <typename T>
nn::Matrix<T> per_sample_gradients(nn::Network<T>& net, const nn::Matrix<T>& x);

/// Exact directional derivatives grad_theta Q(x_i) . U for every row (forward-mode, batched, for
/// MLPs of Linear, Fourier-feature and activation layers; others fall back to per-sample
/// gradients).
template <typename T>
nn::Vector<T> directional_derivative(nn::Network<T>& net, const nn::Matrix<T>& x,
                                     const nn::Vector<T>& u);

struct NtkMetrics {
  int n = 0;
  double mean_diagonal = 0;          ///< mean K_ii
  double mean_abs_off_diagonal = 0;  ///< mean |K_ij|, i != j
  double ratio = 0;  ///< mean |off-diagonal| / mean diagonal: smaller = stronger diagonal
  /// Fraction of rows meeting Theorem 1's condition (7) with uniform rho:
  /// (1 + gamma) sum_{j != i} |K_ij| <= (1 - gamma) K_ii.
  double condition7_fraction = 0;
  double gamma = 0.99;
  /// srank_delta (Kumar et al. 2020): smallest k with sum_{i<=k} s_i >= (1 - delta) sum_i s_i.
  int effective_rank = 0;
  double delta = 0.01;
};

NtkMetrics ntk_metrics(const nn::MatrixD& k, double gamma = 0.99, double delta = 0.01);

/// Writes K as CSV (n rows of n values, %.9g), atomically (support/atomic_file.h). Throws
/// std::runtime_error naming the file.
void write_kernel_csv(const std::string& path, const nn::MatrixD& k);

/// Viridis colour of t in [0, 1] (clamped), from a polynomial fit of matplotlib's map.
void viridis(double t, unsigned char rgb[3]);

/// Heatmap panels side by side (each `cell` pixels per entry, linear colour scale from the
/// panel's min to its max entry, as the paper's Figures 4, 5 and 9), with a colour bar at the
/// right when `colour_bar`.
tasks::Image kernel_heatmap(const std::vector<nn::MatrixD>& kernels, int cell = 0,
                            bool colour_bar = true);

}  // namespace ntk_sac::pretrain
