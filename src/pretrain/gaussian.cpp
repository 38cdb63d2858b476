// GCC 12 reports a false "used uninitialized" inside its own AVX-512 intrinsics
// (_mm512_undefined_epi32, inlined through Eigen's vectorised sin/cos) at -O3; the warning is
// emitted at the header's location, so it can only be silenced before the headers, and this file
// holds nothing else.
#pragma GCC diagnostic ignored "-Wuninitialized"

#include "ntk_sac/pretrain/objective.h"

namespace ntk_sac::pretrain {

// ---- Gaussian draws -------------------------------------------------------------------------

GaussianSource::GaussianSource(std::uint64_t seed) {
  for (auto& s : s_) {  // splitmix64 seeding, as xoshiro's authors recommend
    seed += 0x9E3779B97F4A7C15ULL;
    std::uint64_t z = seed;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    s = z ^ (z >> 31);
  }
}

std::uint64_t GaussianSource::next() {  // xoshiro256+
  const std::uint64_t result = s_[0] + s_[3];
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = (s_[3] << 45) | (s_[3] >> 19);
  return result;
}

template <typename T>
void GaussianSource::fill(nn::Vector<T>& u) {
  const Eigen::Index n = u.size(), half = (n + 1) / 2;
  u1_.resize(half);
  u2_.resize(half);
  const float scale = 1.0f / 16777216.0f;  // 24-bit uniforms
  for (Eigen::Index i = 0; i < half; ++i) {
    const std::uint64_t r = next();
    u1_[i] = float((r >> 40) + 1) * scale;  // (0, 1]: log is finite
    u2_[i] = float((r >> 16) & 0xFFFFFF) * scale;
  }
  // Box-Muller, vectorised by Eigen: one pair of normals per pair of uniforms. In place in the
  // members (radius over u1_, angle over u2_): no allocation once they have their size.
  u1_ = (-2.0f * u1_.log()).sqrt();
  u2_ *= 6.2831853071795864f;
  u.head(half) = (u1_ * u2_.cos()).template cast<T>().matrix();
  u.tail(n - half) = (u1_ * u2_.sin()).head(n - half).template cast<T>().matrix();
}

template void GaussianSource::fill<float>(nn::Vector<float>&);
template void GaussianSource::fill<double>(nn::Vector<double>&);

}  // namespace ntk_sac::pretrain
