// Optimisers against hand-computed steps of torch.optim's formulas.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/network.h"
#include "ntk_sac/nn/optim.h"

namespace ntk_sac::nn {
namespace {

TEST(Sgd, DescentAndAscent) {
  VectorD p(2), g(2);
  p << 1.0, -2.0;
  g << 0.5, 4.0;
  Sgd<double>(0.1).step(VectorMap<double>(p.data(), 2), ConstVectorMap<double>(g.data(), 2));
  EXPECT_DOUBLE_EQ(p[0], 1.0 - 0.05);
  EXPECT_DOUBLE_EQ(p[1], -2.0 - 0.4);
  Sgd<double>(0.1, true).step(VectorMap<double>(p.data(), 2), ConstVectorMap<double>(g.data(), 2));
  EXPECT_DOUBLE_EQ(p[0], 1.0);
  EXPECT_DOUBLE_EQ(p[1], -2.0);
}

TEST(Adam, TwoStepsByHand) {
  const double lr = 0.01, b1 = 0.9, b2 = 0.999, eps = 1e-8;
  VectorD p(1), g(1);
  p << 1.0;
  Adam<double> adam(1, lr, b1, b2, eps);
  // Step 1, g = 2: m = 0.2, v = 0.004; m_hat = 2, v_hat = 4 -> p -= lr * 2 / (2 + eps').
  g << 2.0;
  adam.step(VectorMap<double>(p.data(), 1), ConstVectorMap<double>(g.data(), 1));
  double m = 0.2, v = 0.004;
  double expected = 1.0 - lr / (1 - b1) * m / (std::sqrt(v) / std::sqrt(1 - b2) + eps);
  EXPECT_NEAR(p[0], expected, 1e-15);
  EXPECT_NEAR(p[0], 1.0 - lr, 1e-8);  // Adam's first step has size lr
  // Step 2, g = -1.
  g << -1.0;
  adam.step(VectorMap<double>(p.data(), 1), ConstVectorMap<double>(g.data(), 1));
  m = b1 * m + (1 - b1) * -1.0;
  v = b2 * v + (1 - b2) * 1.0;
  expected -= lr / (1 - b1 * b1) * m / (std::sqrt(v) / std::sqrt(1 - b2 * b2) + eps);
  EXPECT_NEAR(p[0], expected, 1e-15);
  EXPECT_EQ(adam.steps(), 2);
}

TEST(Adam, EpsIsAddedAfterTheBiasCorrectedSqrt) {
  // torch adds eps to sqrt(v)/sqrt(1-b2^t), not to sqrt(v): visible with a large eps.
  VectorD p = VectorD::Zero(1), g = VectorD::Constant(1, 1e-3);
  Adam<double> adam(1, 1.0, 0.9, 0.999, 0.1);
  adam.step(VectorMap<double>(p.data(), 1), ConstVectorMap<double>(g.data(), 1));
  const double v_hat_sqrt = 1e-3;  // sqrt(v / (1 - b2)) with v = (1-b2) g^2
  EXPECT_NEAR(p[0], -1e-3 / (v_hat_sqrt + 0.1), 1e-12);
}

TEST(Adam, RejectsMismatchedSize) {
  VectorD p = VectorD::Zero(3), g = VectorD::Zero(3);
  Adam<double> adam(2, 0.1);
  EXPECT_THROW(adam.step(VectorMap<double>(p.data(), 3), ConstVectorMap<double>(g.data(), 3)),
               std::invalid_argument);
}

TEST(SoftUpdate, Polyak) {
  VectorF target = VectorF::Constant(3, 1.f), source = VectorF::Constant(3, 3.f);
  soft_update(VectorMap<float>(target.data(), 3), ConstVectorMap<float>(source.data(), 3), 0.005);
  EXPECT_FLOAT_EQ(target[0], 0.005f * 3 + 0.995f * 1);
}

// Parameter-sized vectors are updated in blocks on the gemm threads: element for element the same
// arithmetic, so two threads give bit-identical results to one, block edges included.
TEST(ParallelUpdates, TwoThreadsMatchOneBitForBit) {
  const Eigen::Index n = 300007;  // above the parallel threshold, odd
  std::mt19937_64 rng(3);
  std::normal_distribution<float> normal;
  VectorF p0(n), g(n), target0(n);
  for (Eigen::Index i = 0; i < n; ++i)
    p0[i] = normal(rng), g[i] = normal(rng), target0[i] = normal(rng);
  auto run = [&](int threads, VectorF& p, VectorF& target, VectorF& zeroed) {
    set_num_threads(threads);
    p = p0;
    target = target0;
    Adam<float> adam(n, 1e-3);
    for (int step = 0; step < 3; ++step)
      adam.step(VectorMap<float>(p.data(), n), ConstVectorMap<float>(g.data(), n));
    soft_update(VectorMap<float>(target.data(), n), ConstVectorMap<float>(p.data(), n), 0.005);
    zeroed = g;
    set_zero(VectorMap<float>(zeroed.data(), n));
    set_num_threads(1);
  };
  VectorF p1, t1, z1, p2, t2, z2;
  run(1, p1, t1, z1);
  run(2, p2, t2, z2);
  EXPECT_TRUE(p1 == p2);
  EXPECT_TRUE(t1 == t2);
  EXPECT_TRUE(z2.isZero(0));
  EXPECT_FALSE(p1 == p0);  // the steps did move every parameter
  EXPECT_FLOAT_EQ(t1[n - 1], 0.005f * p1[n - 1] + 0.995f * target0[n - 1]);
}

}  // namespace
}  // namespace ntk_sac::nn
