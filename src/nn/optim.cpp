#include "ntk_sac/nn/optim.h"

#include <algorithm>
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
  // Memory-bound: on the gemm threads for large vectors, in cache-sized chunks so that the three
  // statements stream the vectors once.
  parallel_blocks(m_.size(), 1 << 16, [&](std::int64_t begin, std::int64_t count) {
    constexpr std::int64_t kChunk = 4096;
    for (std::int64_t i = begin; i < begin + count; i += kChunk) {
      const Eigen::Index c = Eigen::Index(std::min(kChunk, begin + count - i));
      auto m = m_.segment(i, c), v = v_.segment(i, c);
      const auto g = grads.segment(i, c);
      m = b1 * m + (T(1) - b1) * g;
      v = b2 * v + (T(1) - b2) * g.cwiseAbs2();
      params.segment(i, c).array() -=
          step_size * m.array() / (v.array().sqrt() * inv_bias2_sqrt + eps);
    }
  });
}

template class Adam<float>;
template class Adam<double>;

}  // namespace ntk_sac::nn
