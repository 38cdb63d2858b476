// The pretraining objectives of one critic head on a batch [x; x'] of 2B rows (rows 0..B-1 are
// x_i = (s_i, a_i), rows B..2B-1 are x'_i = (s'_i, a'_i)):
//   surrogate (Eq. 12): J = (1/B) sum_i [a S d_i^2 - b S |d_i d'_i|],
//     d_i = (Q(theta + mu U; x_i) - Q(theta; x_i)) / mu, S = ||U||^2,
//   exact (Eq. 9):     J = (1/B) sum_i [a ||g_i||^2 - b |g_i . g'_i|], g_i = grad Q(x_i).
// Both return J and write grad_theta J. See docs/pretraining.md for the derivations.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "ntk_sac/nn/network.h"

namespace ntk_sac::pretrain {

struct ObjectiveCoefficients {
  double a = 1;
  double b = 1;
  double mu = 1e-4;  ///< smoothing of the surrogate; unused by the exact objective
};

/// J_SUR and its exact gradient: forward and backward passes at theta + mu U and at theta over the
/// whole 2B batch with per-sample output weights
///   w_i = S / (B mu) (2 a d_i - b sgn(d_i d'_i) d'_i),  w'_i = S / (B mu) (-b sgn(d_i d'_i) d_i)
/// and grad J = grad_{theta + mu U} (w . Q) - grad_theta (w . Q). No per-sample loop.
template <typename T>
class SurrogateObjective {
 public:
  /// `net` is the head it will be evaluated on; a twin with its own buffers holds theta + mu U.
  explicit SurrogateObjective(const nn::Network<T>& net) : twin_(net) {}
  /// J_SUR at net's parameters for direction u (size P); grad (size P) is overwritten.
  double evaluate(nn::Network<T>& net, const nn::Matrix<T>& x2, const nn::Vector<T>& u,
                  const ObjectiveCoefficients& c, nn::Vector<T>& grad);
  /// d_i of the last evaluate() (2B values: d then d'), in double.
  const nn::VectorD& directional_differences() const { return d_; }

 private:
  nn::Network<T> twin_;
  nn::Matrix<T> weights_;
  nn::VectorD d_;
};

/// The exact objective Eq. 9 on a batch, in double. Value: the closed-form NTK entries K_ii and
/// K_ii' (no Jacobian). Gradient: (1/B) sum_r H_r v_r over the 2B rows, with the per-row
/// directions v_i = 2 a g_i - b s_i g'_i, v'_i = -b s_i g_i (s_i = sgn(g_i . g'_i)), H_r the
/// Hessian of Q at row r. It is computed batched and exactly (no finite differences) by one
/// forward-over-reverse pass (Pearlmutter's R-operator) with a different parameter tangent per
/// row: each v_r is, per Linear layer, V_r = alpha_r delta_i h_i^T + beta_r delta'_i h'_i^T (plus
/// the bias and LayerNorm terms), so V_r h_r and V_r^T delta_r reduce to row-wise dot products of
/// the first pass's activations and deltas, and the summed gradient of a layer is two GEMMs.
/// Passes over the 2B rows: forward and backward (they also give the value), tangent forward,
/// tangent backward. Cost: six GEMMs of 2B x n x n per hidden Linear layer, the arithmetic of a
/// J_SUR step in double (measured: about its time, ~2.3x the float J_SUR step; 0.75 s for both
/// heads of a 1024 x 2 critic at batch 1024 on one core, ~60x less than evaluate_per_pair()).
/// Networks with a layer other than linear, relu, tanh, layer_norm use evaluate_per_pair().
class ExactObjective {
 public:
  explicit ExactObjective(const nn::Network<double>& net) : twin_(net) {}
  double evaluate(nn::Network<double>& net, const nn::MatrixD& x2, const ObjectiveCoefficients& c,
                  nn::VectorD& grad);
  /// Value only (closed form, batched).
  static double value(nn::Network<double>& net, const nn::MatrixD& x2,
                      const ObjectiveCoefficients& c);
  /// Whether evaluate() is batched for this architecture (every layer linear, relu, tanh or
  /// layer_norm).
  static bool batched(const nn::Network<double>& net);
  /// The same objective and gradient by a loop over the pairs: per-sample gradients and
  /// Hessian-vector products by central differences of them (step 1e-4 / |v| along each v).
  /// Any layer type; O(B) passes of one row each. The reference the batched gradient is tested
  /// against, and the fallback for layers the batched path does not know.
  double evaluate_per_pair(nn::Network<double>& net, const nn::MatrixD& x2,
                           const ObjectiveCoefficients& c, nn::VectorD& grad);

 private:
  // The passes of evaluate() (see objective.cpp for the maths).
  double first_pass(nn::Network<double>& net, const nn::MatrixD& x2, const ObjectiveCoefficients& c,
                    Eigen::Index b);
  void forward_tangents(const nn::Network<double>& net);
  void backward_tangents(nn::Network<double>& net, nn::VectorD& grad);
  void layer_norm_backward_tangent(nn::Network<double>& net, int l, double* g, bool need_input);
  void normalized_tangent(const nn::LayerNorm<double>& ln, const nn::MatrixD& t);  // xhat_dot_
  void gamma_tangent(const nn::LayerNorm<double>& ln, const nn::MatrixD& d);       // gamma_dot_

  nn::Network<double> twin_;  ///< theta +- eps v of evaluate_per_pair()
  // Work space of the batched gradient, reused while the batch size stays the same.
  nn::MatrixD ones_;
  nn::VectorD self_, cross_, alpha_, beta_, coef_top_, coef_bottom_;
  nn::VectorD mean_[5];
  std::vector<std::size_t> offsets_;
  std::vector<nn::MatrixD> tangent_;  ///< forward tangents R{h} of every activation
  int first_tangent_ = 0;             ///< tangent_[l] is exactly zero for l < first_tangent_
  nn::MatrixD back_, back_next_, xhat_dot_, gamma_dot_;
};

/// Fills u with N(0, 1) draws, fast (xoshiro256+ and a vectorised Box-Muller): U spans every
/// critic parameter (10^6 for a 1024 x 2 critic) and is drawn at every step.
class GaussianSource {
 public:
  explicit GaussianSource(std::uint64_t seed);
  template <typename T>
  void fill(nn::Vector<T>& u);

 private:
  std::uint64_t next();
  std::uint64_t s_[4];
  Eigen::ArrayXf u1_, u2_;
};

}  // namespace ntk_sac::pretrain
