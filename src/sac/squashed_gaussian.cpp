#include "ntk_sac/sac/squashed_gaussian.h"

#include <algorithm>

namespace ntk_sac::sac {

template <typename T>
void SquashedGaussian<T>::sample(const nn::Matrix<T>& actor_out, const nn::Matrix<T>& eps,
                                 T log_std_min, T log_std_max) {
  const Eigen::Index a = actor_out.cols() / 2;
  half_range_ = T(0.5) * (log_std_max - log_std_min);
  tanh_raw = actor_out.rightCols(a).array().tanh();
  log_std = log_std_min + half_range_ * (tanh_raw.array() + T(1));
  std_eps = log_std.array().exp() * eps.array();
  u = actor_out.leftCols(a) + std_eps;
  action = u.array().tanh();
  // log N(u; mu, std) with (u - mu) / std = eps exactly, minus log(1 - tanh(u)^2) stably:
  // softplus(-2u) = max(-2u, 0) + log1p(exp(-|2u|)).
  const T log_sqrt_2pi = T(0.5 * std::log(2 * M_PI));
  const auto two_u = T(2) * u.array();
  const auto softplus_m2u = (-two_u).max(T(0)) + (-two_u.abs()).exp().log1p();
  const auto gaussian = T(-0.5) * eps.array().square() - log_std.array() - log_sqrt_2pi;
  if (squash_epsilon > 0) {
    // Scalar: GCC 12 warns falsely inside the AVX-512 intrinsics of Eigen's vectorised log here.
    log_prob = gaussian.matrix().rowwise().sum();
    for (Eigen::Index r = 0; r < action.rows(); ++r)
      for (Eigen::Index c = 0; c < a; ++c)
        log_prob[r] -=
            std::log(std::max(T(1) - action(r, c) * action(r, c), T(0)) + squash_epsilon);
    return;
  }
  const auto log_det = T(2) * (T(M_LN2) - u.array() - softplus_m2u);
  log_prob = (gaussian - log_det).matrix().rowwise().sum();
}

template <typename T>
void SquashedGaussian<T>::backward(const nn::Matrix<T>& grad_action,
                                   const nn::Vector<T>& grad_log_prob,
                                   nn::Matrix<T>& grad_actor_out) const {
  const Eigen::Index a = action.cols();
  // d(-log(1 - tanh^2 u))/du = 2 tanh(u); d(tanh u)/du = 1 - tanh^2 u. The Gaussian term, with
  // u = mu + std eps, depends on mu not at all and on log_std as -1 per dimension.
  grad_actor_out.resize(action.rows(), 2 * a);
  auto g_u = grad_actor_out.leftCols(a);
  if (squash_epsilon > 0) {  // d(-log(relu(1 - a^2) + e))/du = 2 a (1 - a^2) / (relu(1 - a^2) + e)
    for (Eigen::Index r = 0; r < action.rows(); ++r)
      for (Eigen::Index c = 0; c < a; ++c) {
        const T x = action(r, c), m = std::max(T(1) - x * x, T(0));
        g_u(r, c) = grad_action(r, c) * (T(1) - x * x) +
                    grad_log_prob[r] * T(2) * x * m / (m + squash_epsilon);
      }
  } else
    g_u = (grad_action.array() * (T(1) - action.array().square()) +
           (action.array().colwise() * grad_log_prob.array()) * T(2))
              .matrix();
  grad_actor_out.rightCols(a) =
      ((g_u.array() * std_eps.array()).colwise() - grad_log_prob.array()) * half_range_ *
      (T(1) - tanh_raw.array().square());
}

template <typename T>
void deterministic_action(const nn::Matrix<T>& actor_out, nn::Matrix<T>& action) {
  action = actor_out.leftCols(actor_out.cols() / 2).array().tanh();
}

template class SquashedGaussian<float>;
template class SquashedGaussian<double>;
template void deterministic_action<float>(const nn::Matrix<float>&, nn::Matrix<float>&);
template void deterministic_action<double>(const nn::Matrix<double>&, nn::Matrix<double>&);

}  // namespace ntk_sac::sac
