// pytorch_sac's actor distribution: a diagonal Gaussian in u, squashed by a = tanh(u).
//   log_std = lo + (hi - lo) (tanh(raw) + 1) / 2           (so log_std lies in [lo, hi])
//   u = mu + exp(log_std) eps,  eps ~ N(0, I)              (rsample: reparameterised)
//   log pi(a) = sum_i [ log N(u_i; mu_i, std_i) - 2 (log 2 - u_i - softplus(-2 u_i)) ]
// The deterministic action is tanh(mu). Batched over rows; no per-sample loops.
#pragma once

#include <cmath>

#include "ntk_sac/nn/tensor.h"

namespace ntk_sac::sac {

template <typename T>
T softplus(T x) {
  return std::max(x, T(0)) + std::log1p(std::exp(-std::abs(x)));
}
/// log |d tanh(u) / du| = log(1 - tanh(u)^2), in pytorch_sac's stable form.
template <typename T>
T tanh_log_det_jacobian(T u) {
  return T(2) * (T(M_LN2) - u - softplus(T(-2) * u));
}
template <typename T>
T squash_log_std(T raw, T lo, T hi) {
  return lo + T(0.5) * (hi - lo) * (std::tanh(raw) + T(1));
}

template <typename T>
class SquashedGaussian {
 public:
  /// From the actor's output [mu | raw] (B x 2A) and noise eps (B x A): samples and log-probs.
  void sample(const nn::Matrix<T>& actor_out, const nn::Matrix<T>& eps, T log_std_min,
              T log_std_max);
  /// Given dL/d(action) (B x A) and dL/d(log_prob) (B), writes dL/d(actor_out) (B x 2A)
  /// through the reparameterisation of the last sample().
  void backward(const nn::Matrix<T>& grad_action, const nn::Vector<T>& grad_log_prob,
                nn::Matrix<T>& grad_actor_out) const;

  /// 0: log(1 - tanh(u)^2) exactly (pytorch_sac). > 0: pytorch_sac_ae's log(relu(1 - a^2) + this),
  /// with a = tanh(u) (1e-6 there).
  T squash_epsilon = 0;
  nn::Matrix<T> tanh_raw, log_std, std_eps, u, action;  // B x A each (std_eps = std * eps)
  nn::Vector<T> log_prob;                               // B, summed over action dimensions

 private:
  T half_range_ = 0;
};

/// tanh(mu) of an actor output row block: the deterministic (evaluation) action.
template <typename T>
void deterministic_action(const nn::Matrix<T>& actor_out, nn::Matrix<T>& action);

}  // namespace ntk_sac::sac
