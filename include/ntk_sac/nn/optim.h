// Optimisers with torch.optim semantics, acting on a whole parameter vector at once.
#pragma once

#include <cstdint>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/tensor.h"

namespace ntk_sac::nn {

/// torch.optim.SGD without momentum: theta -= lr * g (theta += lr * g when `maximize`).
template <typename T>
class Sgd {
 public:
  explicit Sgd(double lr, bool maximize = false) : lr_(lr), maximize_(maximize) {}
  void step(VectorMap<T> params, ConstVectorMap<T> grads) const {
    params += T(maximize_ ? lr_ : -lr_) * grads;
  }
  double lr() const { return lr_; }

 private:
  double lr_;
  bool maximize_;
};

/// torch.optim.Adam (no weight decay, no amsgrad):
///   m = b1 m + (1-b1) g;  v = b2 v + (1-b2) g^2
///   theta -= lr / (1-b1^t) * m / (sqrt(v) / sqrt(1-b2^t) + eps)
template <typename T>
class Adam {
 public:
  Adam() = default;
  Adam(std::size_t size, double lr, double beta1 = 0.9, double beta2 = 0.999, double eps = 1e-8)
      : lr_(lr), beta1_(beta1), beta2_(beta2), eps_(eps) {
    m_ = Vector<T>::Zero(Eigen::Index(size));
    v_ = Vector<T>::Zero(Eigen::Index(size));
  }
  void step(VectorMap<T> params, ConstVectorMap<T> grads);

  std::int64_t steps() const { return t_; }
  double lr() const { return lr_; }
  /// State for checkpoints: first and second moments and the step count.
  Vector<T>& first_moment() { return m_; }
  Vector<T>& second_moment() { return v_; }
  const Vector<T>& first_moment() const { return m_; }
  const Vector<T>& second_moment() const { return v_; }
  void set_steps(std::int64_t t) { t_ = t; }

 private:
  double lr_ = 1e-3, beta1_ = 0.9, beta2_ = 0.999, eps_ = 1e-8;
  std::int64_t t_ = 0;
  Vector<T> m_, v_;
};

/// target = tau * source + (1 - tau) * target (pytorch_sac's soft_update_params).
template <typename T>
void soft_update(VectorMap<T> target, ConstVectorMap<T> source, double tau) {
  parallel_blocks(target.size(), 1 << 16, [&](std::int64_t begin, std::int64_t count) {
    auto t = target.segment(begin, count);
    t = T(tau) * source.segment(begin, count) + T(1 - tau) * t;
  });
}

}  // namespace ntk_sac::nn
