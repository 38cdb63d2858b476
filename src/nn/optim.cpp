#include "ntk_sac/nn/optim.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace ntk_sac::nn {

template <typename T>
void Adam<T>::step(VectorMap<T> params, ConstVectorMap<T> grads) {
  if (params.size() != m_.size() || grads.size() != m_.size())
    throw std::invalid_argument("Adam::step: " + std::to_string(params.size()) +
                                " parameters for an optimiser of " + std::to_string(m_.size()));
  ++t_;
  const double bias1 = 1 - std::pow(beta1_, double(t_));
  const double bias2_sqrt = std::sqrt(1 - std::pow(beta2_, double(t_)));
  const T b1 = T(beta1_), b2 = T(beta2_), step_size = T(lr_ / bias1);
  const T inv_bias2_sqrt = T(1 / bias2_sqrt), eps = T(eps_);
  // One fused pass over the vectors (Eigen evaluates each statement as a single loop).
  m_ = b1 * m_ + (T(1) - b1) * grads;
  v_ = b2 * v_ + (T(1) - b2) * grads.cwiseAbs2();
  params.array() -= step_size * m_.array() / (v_.array().sqrt() * inv_bias2_sqrt + eps);
}

template class Adam<float>;
template class Adam<double>;

}  // namespace ntk_sac::nn
