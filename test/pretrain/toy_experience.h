// The pretraining tests' experience: random-walk episodes of a toy 3-d state with a 1-d action.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "ntk_sac/pretrain/experience.h"

namespace ntk_sac::test {

/// `episodes` episodes of `steps` transitions: s' = 0.9 s + 0.3 a + noise, a and s_0 uniform in
/// [-1, 1].
inline pretrain::Experience toy_experience(int episodes, int steps, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<pretrain::Transition> ts;
  for (int ep = 0; ep < episodes; ++ep) {
    std::vector<float> s = {u(rng), u(rng), u(rng)};
    for (int k = 0; k < steps; ++k) {
      pretrain::Transition t;
      t.task = "toy";
      t.episode = std::uint32_t(ep);
      t.step = std::uint32_t(k);
      t.observation = s;
      t.action = {u(rng)};
      for (auto& v : s) v = 0.9f * v + 0.3f * t.action[0] + 0.1f * u(rng);
      t.next_observation = s;
      ts.push_back(t);
    }
  }
  return pretrain::make_experience(ts);
}

}  // namespace ntk_sac::test
