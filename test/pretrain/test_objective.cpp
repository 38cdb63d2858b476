// J_SUR and the exact objective: gradients against finite differences, the surrogate's
// expectation over U against the exact NTK entries, and the precision of the finite difference
// Q(theta + mu U) - Q(theta) at Table A.1's mu in float and double.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "ntk_sac/nn/init.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/pretrain/objective.h"

namespace ntk_sac::pretrain {
namespace {

nn::Network<double> tiny(nn::ActivationKind act, std::uint64_t seed = 5) {
  auto net = nn::make_mlp<double>({4, {6, 5}, 1, act, false});
  std::mt19937_64 rng(seed);
  net.initialize(nn::Init::kPyTorchDefault, rng);
  return net;
}

double surrogate_value(const nn::Network<double>& net, const nn::MatrixD& x2, const nn::VectorD& u,
                       const ObjectiveCoefficients& c) {
  nn::Network<double> copy(net);
  SurrogateObjective<double> obj(copy);
  nn::VectorD g;
  return obj.evaluate(copy, x2, u, c, g);
}

class SurrogateGradient : public ::testing::TestWithParam<nn::ActivationKind> {};

TEST_P(SurrogateGradient, MatchesFiniteDifferencesOfJSurWithFixedU) {
  auto net = tiny(GetParam());
  const nn::MatrixD x2 = nn::MatrixD::Random(2 * 6, 4);
  std::mt19937_64 rng(9);
  nn::VectorD u(Eigen::Index(net.num_parameters()));
  nn::normal_(u.data(), std::size_t(u.size()), rng);
  // a != b so the two terms are told apart; the gradient formula is exact for every mu.
  const ObjectiveCoefficients c{1.5, 0.7, 1e-3};
  SurrogateObjective<double> obj(net);
  nn::VectorD grad;
  obj.evaluate(net, x2, u, c, grad);
  const double h = 1e-6;
  double worst = 0, scale = grad.cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < grad.size(); ++i) {
    nn::Network<double> p(net), m(net);
    p.parameters()[i] += h;
    m.parameters()[i] -= h;
    const double fd = (surrogate_value(p, x2, u, c) - surrogate_value(m, x2, u, c)) / (2 * h);
    worst = std::max(worst, std::abs(fd - grad[i]));
  }
  EXPECT_LT(worst, 1e-5 * scale) << "max |grad| " << scale;
}

INSTANTIATE_TEST_SUITE_P(Activations, SurrogateGradient,
                         ::testing::Values(nn::ActivationKind::kReLU, nn::ActivationKind::kTanh));

// E_U[d^2] = |g|^2 and E_U[d d'] = g . g' for d = g . U (U ~ N(0, I)); with S = |U|^2 kept, as
// Eq. 12 does, E[S d^2] = (P + 2) |g|^2 and E[S d d'] = (P + 2) g . g': the surrogate's two terms
// estimate the exact ones up to the constant P + 2, which lambda absorbs. Tolerance: 5 standard
// errors of the Monte-Carlo mean (estimated from the samples), so a correct implementation fails
// with probability ~1e-6 per comparison, and a missing or doubled S, a wrong sign or a mu scale
// error fails by many standard errors.
TEST(SurrogateExpectation, TermsMatchExactNtkEntries) {
  auto net = tiny(nn::ActivationKind::kTanh, 11);
  const int b = 3;
  const nn::MatrixD x2 = nn::MatrixD::Random(2 * b, 4);
  const nn::MatrixD k = ntk(net, x2);
  const double p = double(net.num_parameters());
  SurrogateObjective<double> obj(net);
  GaussianSource gauss(123);
  nn::VectorD u(Eigen::Index(net.num_parameters())), grad;
  const int draws = 40000;
  const ObjectiveCoefficients c{1, 1, 1e-6};
  // Columns: d_i^2, S d_i^2 / (P + 2), d_i d'_i, S d_i d'_i / (P + 2), for i < b.
  Eigen::ArrayXXd samples(draws, 4 * b);
  for (int t = 0; t < draws; ++t) {
    gauss.fill(u);
    obj.evaluate(net, x2, u, c, grad);
    const auto& d = obj.directional_differences();
    const double s = u.squaredNorm() / (p + 2);
    for (int i = 0; i < b; ++i) {
      samples(t, 4 * i + 0) = d[i] * d[i];
      samples(t, 4 * i + 1) = s * d[i] * d[i];
      samples(t, 4 * i + 2) = d[i] * d[b + i];
      samples(t, 4 * i + 3) = s * d[i] * d[b + i];
    }
  }
  const Eigen::ArrayXd mean = samples.colwise().mean();
  const Eigen::ArrayXd se =
      ((samples.rowwise() - mean.transpose()).square().colwise().sum() / (draws - 1)).sqrt() /
      std::sqrt(double(draws));
  for (int i = 0; i < b; ++i) {
    const double norm2 = k(i, i), cross = k(i, b + i);
    for (int col : {0, 1}) {
      EXPECT_NEAR(mean[4 * i + col], norm2, 5 * se[4 * i + col]) << "pair " << i << " col " << col;
      EXPECT_LT(se[4 * i + col], 0.05 * norm2);  // the test has the power to see a 20% error
    }
    for (int col : {2, 3})
      EXPECT_NEAR(mean[4 * i + col], cross, 5 * se[4 * i + col]) << "pair " << i << " col " << col;
  }
}

double median(Eigen::ArrayXd v) {
  std::sort(v.data(), v.data() + v.size());
  return v[v.size() / 2];
}

// How close (Q(theta + mu U) - Q(theta)) / mu is to the exact directional derivative grad Q . U
// (forward mode, double) at Table A.1's mu, for pytorch_sac-initialised critics on [-1, 1]^24
// inputs, in float and in double; medians over 64 samples of the relative error. Two effects mix:
// the finite difference's own bias (O(mu), plus ReLU units that switch within mu U: this is the
// smoothing the method asks for, the same in any precision) and rounding (float only: the
// difference of two O(1) outputs that agree to ~mu |d|). The smooth Tanh critic isolates them.
// Measured: see the printed table (docs/pretraining.md quotes it). Precision::kAuto follows.
TEST(FiniteDifferenceAccuracy, DoubleStaysAccurateAtTableA1Mu) {
  for (auto act : {nn::ActivationKind::kTanh, nn::ActivationKind::kReLU})
    for (int width : {256, 1024}) {
      nn::MlpSpec spec{24, {width, width}, 1, act, false};
      auto f = nn::make_mlp<float>(spec);
      std::mt19937_64 rng(1);
      f.initialize(nn::Init::kOrthogonal, rng);
      auto d = nn::make_mlp<double>(spec);
      d.copy_parameters_from(f);
      std::mt19937_64 xr(2);
      std::uniform_real_distribution<double> unif(-1, 1);
      nn::MatrixD x(64, 24);
      for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = unif(xr);
      const nn::MatrixF xf = x.cast<float>();
      nn::VectorD u(Eigen::Index(d.num_parameters()));
      nn::normal_(u.data(), std::size_t(u.size()), rng);
      const nn::VectorF uf = u.cast<float>();
      const nn::VectorD exact = directional_derivative(d, x, u);
      for (double mu : {1e-6, 1e-5, 1e-4}) {
        nn::Network<double> dp(d);
        dp.parameters() += mu * u;
        const nn::VectorD fd_d = (dp.forward(x).col(0) - d.forward(x).col(0)) / mu;
        nn::Network<float> fp(f);
        fp.parameters() += float(mu) * uf;
        const nn::VectorD fd_f =
            ((fp.forward(xf).col(0) - f.forward(xf).col(0)).cast<double>()) / mu;
        const double err_d = median((fd_d - exact).array().abs() / exact.array().abs());
        const double err_f = median((fd_f - exact).array().abs() / exact.array().abs());
        const double round_f = median((fd_f - fd_d).array().abs() / fd_d.array().abs());
        std::printf(
            "[ measure  ] %s %4d x 2, mu %.0e: |fd - exact| / |exact|: float %.1e, double %.1e;"
            " float vs double %.1e\n",
            nn::to_string(act).c_str(), width, mu, err_f, err_d, round_f);
        // Double: only the finite difference's O(mu) bias (Tanh: ~30 mu; ReLU adds switching
        // units: up to ~400 mu at 1024 x 2).
        EXPECT_LT(err_d, (act == nn::ActivationKind::kTanh ? 100 : 1000) * mu)
            << "double, mu " << mu;
        // float's rounding error at mu = 1e-6 is far beyond double's whole error.
        if (mu == 1e-6) {
          EXPECT_GT(round_f, 1e-3);
        }
      }
    }
}

class ExactGradient : public ::testing::TestWithParam<nn::ActivationKind> {};

TEST_P(ExactGradient, MatchesFiniteDifferencesOfEq9) {
  auto net = tiny(GetParam(), 17);
  const nn::MatrixD x2 = nn::MatrixD::Random(2 * 5, 4);
  const ObjectiveCoefficients c{1.3, 0.6, 0};
  ExactObjective obj(net);
  nn::VectorD grad;
  const double j = obj.evaluate(net, x2, c, grad);
  EXPECT_NEAR(j, ExactObjective::value(net, x2, c), 1e-12 * std::abs(j));
  // The value from the closed form equals the definition on the full NTK.
  const nn::MatrixD k = ntk_naive(net, x2);
  double ref = 0;
  for (int i = 0; i < 5; ++i) ref += c.a * k(i, i) - c.b * std::abs(k(i, 5 + i));
  EXPECT_NEAR(j, ref / 5, 1e-12 * std::abs(ref));
  const double h = 1e-6;
  double worst = 0, scale = grad.cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < grad.size(); ++i) {
    nn::Network<double> p(net), m(net);
    p.parameters()[i] += h;
    m.parameters()[i] -= h;
    const double fd = (ExactObjective::value(p, x2, c) - ExactObjective::value(m, x2, c)) / (2 * h);
    worst = std::max(worst, std::abs(fd - grad[i]));
  }
  EXPECT_LT(worst, 1e-5 * scale) << "max |grad| " << scale;
}

INSTANTIATE_TEST_SUITE_P(Activations, ExactGradient,
                         ::testing::Values(nn::ActivationKind::kReLU, nn::ActivationKind::kTanh));

TEST(GaussianSource, MomentsAndDeterminism) {
  GaussianSource a(7), b(7);
  nn::VectorD x(200001), y(200001);
  a.fill(x);
  b.fill(y);
  EXPECT_EQ(x, y);
  EXPECT_NEAR(x.mean(), 0, 5 / std::sqrt(200001.0));
  EXPECT_NEAR(x.squaredNorm() / x.size(), 1, 5 * std::sqrt(2 / 200001.0));
  EXPECT_NEAR(x.array().square().square().mean(), 3, 0.05);  // kurtosis of a normal
  a.fill(y);
  EXPECT_GT((x - y).norm(), 1);  // the next draw differs
}

}  // namespace
}  // namespace ntk_sac::pretrain
