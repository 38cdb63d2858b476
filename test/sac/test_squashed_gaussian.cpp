// The squashed Gaussian of pytorch_sac's actor: log-probability against the change-of-variables
// formula, against numerical integration of its density, and its reparameterised gradient
// against finite differences.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "ntk_sac/sac/random.h"
#include "ntk_sac/sac/squashed_gaussian.h"

namespace ntk_sac::sac {
namespace {

using nn::MatrixD;
using nn::VectorD;

TEST(SquashedGaussian, LogStdIsSquashedIntoBounds) {
  EXPECT_NEAR(squash_log_std(-50.0, -5.0, 2.0), -5.0, 1e-12);
  EXPECT_NEAR(squash_log_std(50.0, -5.0, 2.0), 2.0, 1e-12);
  EXPECT_NEAR(squash_log_std(0.0, -5.0, 2.0), -1.5, 1e-12);
  // -5 + 0.5 * 7 * (tanh(0.3) + 1)
  EXPECT_NEAR(squash_log_std(0.3, -5.0, 2.0), -5 + 3.5 * (std::tanh(0.3) + 1), 1e-12);
}

TEST(SquashedGaussian, StableLogDetMatchesDirectFormula) {
  for (double u : {-3.0, -0.7, 0.0, 0.2, 1.5, 4.0})
    EXPECT_NEAR(tanh_log_det_jacobian(u), std::log(1 - std::tanh(u) * std::tanh(u)), 1e-12) << u;
  // Where 1 - tanh^2 underflows in float, the stable form stays finite and exact.
  EXPECT_NEAR(tanh_log_det_jacobian(30.0), 2 * (std::log(2.0) - 30.0), 1e-9);
}

TEST(SquashedGaussian, LogProbMatchesChangeOfVariables) {
  const int b = 7, a = 3;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  MatrixD out(b, 2 * a), eps(b, a);
  for (int i = 0; i < out.size(); ++i) out.data()[i] = 1.5 * n01(rng);
  for (int i = 0; i < eps.size(); ++i) eps.data()[i] = n01(rng);
  SquashedGaussian<double> dist;
  dist.sample(out, eps, -5.0, 2.0);
  for (int r = 0; r < b; ++r) {
    double expected = 0;
    for (int j = 0; j < a; ++j) {
      const double mu = out(r, j), log_std = -5 + 3.5 * (std::tanh(out(r, a + j)) + 1);
      const double sigma = std::exp(log_std), u = mu + sigma * eps(r, j);
      EXPECT_NEAR(dist.u(r, j), u, 1e-12);
      EXPECT_NEAR(dist.action(r, j), std::tanh(u), 1e-12);
      // log N(u; mu, sigma) - log |d tanh/du|, each from its textbook form.
      const double log_normal =
          -0.5 * std::pow((u - mu) / sigma, 2) - std::log(sigma) - 0.5 * std::log(2 * M_PI);
      expected += log_normal - std::log(1 - std::tanh(u) * std::tanh(u));
    }
    EXPECT_NEAR(dist.log_prob[r], expected, 1e-9) << "row " << r;
  }
}

TEST(SquashedGaussian, FloatMatchesDouble) {
  const int b = 5, a = 2;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n01;
  MatrixD out(b, 2 * a), eps(b, a);
  for (int i = 0; i < out.size(); ++i) out.data()[i] = n01(rng);
  for (int i = 0; i < eps.size(); ++i) eps.data()[i] = n01(rng);
  SquashedGaussian<double> d;
  SquashedGaussian<float> f;
  d.sample(out, eps, -5.0, 2.0);
  f.sample(out.cast<float>(), eps.cast<float>(), -5.f, 2.f);
  for (int r = 0; r < b; ++r) EXPECT_NEAR(f.log_prob[r], d.log_prob[r], 1e-4);
}

// The density of a = tanh(u), evaluated through the class at a grid of actions (noise chosen so
// that the sample lands on each grid point), integrates to 1 over (-1, 1).
TEST(SquashedGaussian, DensityIntegratesToOne) {
  const int n = 400000;
  for (double mu : {0.0, 0.8, -1.5})
    for (double raw : {-0.6, 0.0, -0.3}) {
      const double log_std = squash_log_std(raw, -5.0, 2.0), sigma = std::exp(log_std);
      MatrixD out(n, 2), eps(n, 1);
      const double h = 2.0 / n;
      for (int i = 0; i < n; ++i) {
        const double act = -1 + (i + 0.5) * h;  // midpoint rule
        out(i, 0) = mu;
        out(i, 1) = raw;
        eps(i, 0) = (std::atanh(act) - mu) / sigma;
      }
      SquashedGaussian<double> dist;
      dist.sample(out, eps, -5.0, 2.0);
      const double integral = dist.log_prob.array().exp().sum() * h;
      EXPECT_NEAR(integral, 1.0, 2e-3) << "mu " << mu << " std " << sigma;
      // And the grid really covers the actions it claims to.
      EXPECT_NEAR(dist.action(n / 3, 0), -1 + (n / 3 + 0.5) * h, 1e-9);
    }
}

// Reparameterised gradient of L = sum(w . a) + sum(c . logpi) with respect to [mu | raw].
// Both squash corrections: pytorch_sac's exact one (0) and pytorch_sac_ae's log(relu(1 - a^2) +
// 1e-6).
void check_backward(double squash_epsilon) {
  const int b = 4, a = 3;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  MatrixD out(b, 2 * a), eps(b, a), w(b, a);
  VectorD c(b);
  for (int i = 0; i < out.size(); ++i) out.data()[i] = n01(rng);
  for (int i = 0; i < eps.size(); ++i) eps.data()[i] = n01(rng);
  for (int i = 0; i < w.size(); ++i) w.data()[i] = n01(rng);
  for (int i = 0; i < b; ++i) c[i] = n01(rng);
  auto loss = [&](const MatrixD& x) {
    SquashedGaussian<double> d;
    d.squash_epsilon = squash_epsilon;
    d.sample(x, eps, -5.0, 2.0);
    return (d.action.array() * w.array()).sum() + d.log_prob.dot(c);
  };
  SquashedGaussian<double> dist;
  dist.squash_epsilon = squash_epsilon;
  dist.sample(out, eps, -5.0, 2.0);
  MatrixD grad;
  dist.backward(w, c, grad);
  const double h = 1e-6;
  for (int i = 0; i < out.size(); ++i) {
    MatrixD p = out, m = out;
    p.data()[i] += h;
    m.data()[i] -= h;
    const double fd = (loss(p) - loss(m)) / (2 * h);
    EXPECT_NEAR(grad.data()[i], fd, 1e-6 * (1 + std::abs(fd))) << "element " << i;
  }
}

TEST(SquashedGaussian, BackwardMatchesFiniteDifferences) { check_backward(0); }
TEST(SquashedGaussian, SacAeBackwardMatchesFiniteDifferences) { check_backward(1e-6); }

TEST(SquashedGaussian, SacAeLogProbIsItsFormula) {
  MatrixD out(2, 2), eps(2, 1);
  out << 0.3, -0.7, 4.0, 1.5;  // the second |u| is large: 1 - a^2 falls below the 1e-6 floor
  eps << 0.5, 2.0;
  SquashedGaussian<double> d;
  d.squash_epsilon = 1e-6;
  d.sample(out, eps, -10.0, 2.0);
  for (int i = 0; i < 2; ++i) {
    const double log_std = -10 + 6 * (std::tanh(out(i, 1)) + 1);
    const double a = std::tanh(out(i, 0) + std::exp(log_std) * eps(i, 0));
    const double expected = -0.5 * eps(i, 0) * eps(i, 0) - log_std - 0.5 * std::log(2 * M_PI) -
                            std::log(std::max(1 - a * a, 0.0) + 1e-6);
    EXPECT_NEAR(d.log_prob[i], expected, 1e-9) << "row " << i;
  }
}

TEST(Random, NormalsHaveUnitMomentsAndAreReproducible) {
  Rng a(9), b(9);
  std::vector<double> x(200001), y(200001);
  fill_normal(x.data(), x.size(), a);
  fill_normal(y.data(), y.size(), b);
  EXPECT_EQ(x, y);
  double mean = 0, var = 0;
  for (double v : x) mean += v / x.size();
  for (double v : x) var += (v - mean) * (v - mean) / x.size();
  EXPECT_NEAR(mean, 0, 0.01);
  EXPECT_NEAR(var, 1, 0.01);
}

}  // namespace
}  // namespace ntk_sac::sac
