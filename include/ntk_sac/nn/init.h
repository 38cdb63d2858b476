// Initialisers with PyTorch's semantics (torch.nn.init) on parameter slices.
#pragma once

#include <cstddef>
#include <random>

#include "ntk_sac/nn/tensor.h"

namespace ntk_sac::nn {

/// torch.nn.init.orthogonal_ (gain 1): a normal matrix, QR, Q scaled by the signs of diag(R),
/// transposed when rows < cols so the result has orthonormal rows or columns.
template <typename T>
void orthogonal_(MatrixMap<T> w, std::mt19937_64& rng);

/// x[i] ~ U(lo, hi).
template <typename T>
void uniform_(T* x, std::size_t n, double lo, double hi, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(lo, hi);
  for (std::size_t i = 0; i < n; ++i) x[i] = T(u(rng));
}

/// x[i] ~ N(0, 1).
template <typename T>
void normal_(T* x, std::size_t n, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t i = 0; i < n; ++i) x[i] = T(g(rng));
}

}  // namespace ntk_sac::nn
