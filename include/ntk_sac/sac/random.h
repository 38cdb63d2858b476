// Random numbers of the SAC agent: seeded, stateless beyond the engine (so that a checkpoint of the
// engine is a checkpoint of the stream), and allocation-free in the hot loop.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>

namespace ntk_sac::sac {

using Rng = std::mt19937_64;

/// SplitMix64: decorrelates seeds derived from (seed, stream, index).
inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream,
                                 std::uint64_t index = 0) {
  return splitmix64(splitmix64(seed ^ splitmix64(stream)) + index);
}

/// Seed of the generator SacAgent(…, seed) initialises its networks from: critic Q1, Q2, then the
/// actor, all from Rng(network_init_seed(seed)). Pretraining uses it to start from the same critic.
inline std::uint64_t network_init_seed(std::uint64_t seed) { return derive_seed(seed, 0); }

/// A uniform double in [0, 1) from the top 53 bits of one draw.
inline double uniform01(Rng& rng) { return double(rng() >> 11) * 0x1.0p-53; }

/// Fills n standard normals by Box-Muller, two per pair of draws. Unlike std::normal_distribution
/// it keeps no hidden cached value, so the engine alone determines the stream.
template <typename T>
void fill_normal(T* out, std::size_t n, Rng& rng) {
  for (std::size_t i = 0; i < n; i += 2) {
    const double u1 = 1.0 - uniform01(rng);  // (0, 1]: log is finite
    const double u2 = uniform01(rng);
    const double r = std::sqrt(-2.0 * std::log(u1));
    out[i] = T(r * std::cos(2.0 * M_PI * u2));
    if (i + 1 < n) out[i + 1] = T(r * std::sin(2.0 * M_PI * u2));
  }
}

/// An unbiased integer in [0, n) (Lemire's multiply-and-reject).
inline std::uint64_t uniform_index(Rng& rng, std::uint64_t n) {
  __uint128_t m = __uint128_t(rng()) * n;
  auto low = std::uint64_t(m);
  if (low < n) {
    const std::uint64_t threshold = (0 - n) % n;
    while (low < threshold) {
      m = __uint128_t(rng()) * n;
      low = std::uint64_t(m);
    }
  }
  return std::uint64_t(m >> 64);
}

/// Engine state as text (the standard's round-trippable form), for checkpoints.
inline std::string rng_state(const Rng& rng) {
  std::ostringstream s;
  s << rng;
  return s.str();
}
inline void set_rng_state(Rng& rng, const std::string& state) {
  std::istringstream s(state);
  s >> rng;
  if (!s) throw std::runtime_error("corrupt random-generator state in checkpoint");
}

}  // namespace ntk_sac::sac
