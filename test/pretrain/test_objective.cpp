// J_SUR and the exact objective: gradients against finite differences, the surrogate's
// expectation over U against the exact NTK entries, and the precision of the finite difference
// Q(theta + mu U) - Q(theta) at Table A.1's mu in float and double.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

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

// max_i |(f(theta + h e_i) - f(theta - h e_i)) / 2h - grad_i| for an objective f of the net.
template <typename F>
double max_central_difference_error(const nn::Network<double>& net, const nn::VectorD& grad, F&& f,
                                    double h = 1e-6) {
  double worst = 0;
  for (Eigen::Index i = 0; i < grad.size(); ++i) {
    nn::Network<double> p(net), m(net);
    p.parameters()[i] += h;
    m.parameters()[i] -= h;
    worst = std::max(worst, std::abs((f(p) - f(m)) / (2 * h) - grad[i]));
  }
  return worst;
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
  const double scale = grad.cwiseAbs().maxCoeff();
  const double worst = max_central_difference_error(
      net, grad, [&](const nn::Network<double>& n) { return surrogate_value(n, x2, u, c); });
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

// The exact objective's batched gradient (R-operator, one tangent pass) against central
// differences of the closed-form value and against the per-pair Hessian-vector products, for
// tiny double MLPs with ReLU, Tanh, and LayerNorm before either.
struct ExactCase {
  nn::ActivationKind activation;
  bool layer_norm;
};

std::string exact_case_name(const ::testing::TestParamInfo<ExactCase>& info) {
  return nn::to_string(info.param.activation) + (info.param.layer_norm ? "LayerNorm" : "");
}

nn::Network<double> tiny_exact(const ExactCase& p, std::uint64_t seed) {
  auto net = nn::make_mlp<double>({4, {6, 5}, 1, p.activation, p.layer_norm});
  std::mt19937_64 rng(seed);
  net.initialize(nn::Init::kPyTorchDefault, rng);
  if (p.layer_norm) {
    // Away from LayerNorm's initial gain 1, bias 0, so that the gain's tangent terms matter.
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    for (const auto& np : net.named_parameters())
      if (net.layer(std::stoi(np.name)).type() == "layer_norm")
        for (std::size_t k = 0; k < np.size; ++k)
          net.parameters()[Eigen::Index(np.offset + k)] += u(rng);
  }
  return net;
}

nn::MatrixD uniform_rows(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  nn::MatrixD x(rows, cols);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = u(rng);
  return x;
}

// b pairs [x; x'] whose ReLU pre-activations are all at least `margin` from the kink: the
// per-pair reference differentiates gradients with a step of 1e-4 in parameter space, which
// across a kink measures the jump, not the Hessian (a test-only selection, row by row).
nn::MatrixD pairs_away_from_kinks(nn::Network<double>& net, int b, double margin,
                                  std::mt19937_64& rng) {
  nn::MatrixD x2(2 * b, net.in_features());
  int kept = 0;
  while (kept < b) {
    const nn::MatrixD cand = uniform_rows(2, net.in_features(), rng);
    net.forward(cand);
    double closest = 1e300;
    for (int l = 0; l < net.num_layers(); ++l)
      if (net.layer(l).type() == "relu")
        closest = std::min(closest, net.activation(l).cwiseAbs().minCoeff());
    if (closest < margin) continue;
    x2.row(kept) = cand.row(0);
    x2.row(b + kept) = cand.row(1);
    ++kept;
  }
  return x2;
}

class ExactGradient : public ::testing::TestWithParam<ExactCase> {};

TEST_P(ExactGradient, BatchedMatchesFiniteDifferencesOfEq9) {
  auto net = tiny_exact(GetParam(), 17);
  ASSERT_TRUE(ExactObjective::batched(net));
  const int b = 5;
  std::mt19937_64 rng(31);
  const nn::MatrixD x2 = uniform_rows(2 * b, 4, rng);
  const ObjectiveCoefficients c{1.3, 0.6, 0};
  ExactObjective obj(net);
  nn::VectorD grad;
  const double j = obj.evaluate(net, x2, c, grad);
  EXPECT_NEAR(j, ExactObjective::value(net, x2, c), 1e-12 * std::abs(j));
  // The value from the closed form equals the definition on the full NTK.
  const nn::MatrixD k = ntk_naive(net, x2);
  double ref = 0;
  for (int i = 0; i < b; ++i) ref += c.a * k(i, i) - c.b * std::abs(k(i, b + i));
  EXPECT_NEAR(j, ref / b, 1e-12 * std::abs(ref));
  // Central differences of the value, step 1e-6: truncation ~1e-12, rounding ~1e-10 relative.
  const double scale = grad.cwiseAbs().maxCoeff();
  const double worst = max_central_difference_error(
      net, grad, [&](nn::Network<double>& n) { return ExactObjective::value(n, x2, c); });
  std::printf("[ measure  ] batched vs finite differences: max error / max |grad| %.1e\n",
              worst / scale);
  EXPECT_LT(worst, 1e-6 * scale) << "max |grad| " << scale;
}

TEST_P(ExactGradient, BatchedMatchesPerPairHessianVectorProducts) {
  // Wider and more pairs than above, a repeated evaluation (buffers reused) and a second batch
  // size (buffers resized). Both signs of g . g' occur in the Tanh cases (counted below); the
  // ReLU kernels here are positive (the last layer alone gives h . h' + 1 >= 1).
  auto net = nn::make_mlp<double>({7, {16, 12}, 1, GetParam().activation, GetParam().layer_norm});
  std::mt19937_64 rng(23);
  net.initialize(nn::Init::kOrthogonal, rng);
  ExactObjective obj(net), ref_obj(net);
  int negative = 0;
  for (int b : {24, 24, 9}) {
    const nn::MatrixD x2 = pairs_away_from_kinks(net, b, 1e-2, rng);
    const ObjectiveCoefficients c{0.8, 1.7, 0};
    nn::VectorD grad, ref;
    const nn::MatrixD k = ntk(net, x2);
    for (int i = 0; i < b; ++i) negative += k(i, b + i) < 0;
    const double j = obj.evaluate(net, x2, c, grad);
    const double j_ref = ref_obj.evaluate_per_pair(net, x2, c, ref);
    EXPECT_NEAR(j, j_ref, 1e-12 * std::abs(j_ref));
    // The reference's own error: the truncation of central differences of gradients with step
    // 1e-4 in parameter space (measured up to ~1e-6 relative with Tanh and LayerNorm, ~1e-12
    // with ReLU, whose Hessian-vector products are piecewise constant along the step).
    const double scale = ref.cwiseAbs().maxCoeff(), err = (grad - ref).cwiseAbs().maxCoeff();
    std::printf("[ measure  ] batch %d, batched vs per pair: max error / max |grad| %.1e\n", b,
                err / scale);
    EXPECT_LT(err, 1e-5 * scale) << "batch " << b;
  }
  if (GetParam().activation == nn::ActivationKind::kTanh) {
    EXPECT_GT(negative, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(Layers, ExactGradient,
                         ::testing::Values(ExactCase{nn::ActivationKind::kReLU, false},
                                           ExactCase{nn::ActivationKind::kTanh, false},
                                           ExactCase{nn::ActivationKind::kReLU, true},
                                           ExactCase{nn::ActivationKind::kTanh, true}),
                         exact_case_name);

// A parameterised layer the batched path does not know (y = s * x, one parameter s):
// evaluate() falls back to the per-pair path and stays correct.
class Scale : public nn::Layer<double> {
 public:
  explicit Scale(int n) : n_(n) {}
  std::string type() const override { return "test_scale"; }
  int in_features() const override { return n_; }
  int out_features() const override { return n_; }
  std::vector<nn::ParameterShape> parameter_shapes() const override { return {{"s", {1}}}; }
  void bind(double* params, double* grads) override {
    s_ = params;
    ds_ = grads;
  }
  void forward(const nn::MatrixD& in, nn::MatrixD& out) override { out = *s_ * in; }
  void backward(const nn::MatrixD& in, const nn::MatrixD&, const nn::MatrixD& grad_out,
                nn::MatrixD* grad_in, bool param_grads, bool accumulate) override {
    if (param_grads) *ds_ = (accumulate ? *ds_ : 0.0) + in.cwiseProduct(grad_out).sum();
    if (grad_in) *grad_in = *s_ * grad_out;
  }
  std::unique_ptr<nn::Layer<double>> clone() const override { return std::make_unique<Scale>(n_); }

 private:
  int n_;
  double *s_ = nullptr, *ds_ = nullptr;
};

TEST(ExactGradientFallback, UnknownLayerUsesPerPairPath) {
  auto net = nn::make_mlp<double>({4, {6}, 1, nn::ActivationKind::kTanh, false});
  nn::Network<double> with_scale;
  for (int i = 0; i < net.num_layers(); ++i) {
    with_scale.add(net.layer(i).clone());
    if (i == 1) with_scale.add(std::make_unique<Scale>(6));
  }
  std::mt19937_64 rng(4);
  with_scale.initialize(nn::Init::kPyTorchDefault, rng);
  with_scale.parameters()[Eigen::Index(4 * 6 + 6)] = 1.3;  // s
  ASSERT_FALSE(ExactObjective::batched(with_scale));
  const nn::MatrixD x2 = uniform_rows(2 * 4, 4, rng);
  const ObjectiveCoefficients c{1, 1, 0};
  ExactObjective obj(with_scale);
  nn::VectorD grad;
  obj.evaluate(with_scale, x2, c, grad);
  const double scale = grad.cwiseAbs().maxCoeff();
  const double worst = max_central_difference_error(
      with_scale, grad, [&](nn::Network<double>& n) { return ExactObjective::value(n, x2, c); });
  EXPECT_LT(worst, 1e-5 * scale) << "max |grad| " << scale;
}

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
