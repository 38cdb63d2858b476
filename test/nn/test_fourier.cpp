// The Fourier-feature layer (FFN's LFF and RFF): its formula, its gradients against central
// differences, its initial distribution, a frozen W under Adam, and its place in an MLP.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

#include "ntk_sac/nn/fourier.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/nn/optim.h"
#include "ntk_sac/support/allocation_counter.h"

namespace ntk_sac::nn {
namespace {

Network<double> fourier_net(int in, int features, double scale, bool frozen) {
  Network<double> net;
  net.add(std::make_unique<FourierFeatures<double>>(in, features, scale, frozen));
  return net;
}

TEST(Fourier, ForwardIsSinOfPiTimesAffine) {
  auto net = fourier_net(3, 5, 2.0, false);
  std::mt19937_64 rng(1);
  net.initialize(Init::kOrthogonal, rng);
  const auto& layer = static_cast<const FourierFeatures<double>&>(net.layer(0));
  const ConstMatrixMap<double> w(layer.weight(), 5, 3);
  const ConstVectorMap<double> c(layer.bias(), 5);
  const MatrixD x = MatrixD::Random(4, 3);
  const MatrixD y = net.forward(x);
  for (int i = 0; i < 4; ++i)
    for (int f = 0; f < 5; ++f) {
      const double z = w.row(f).dot(x.row(i)) + c[f];
      EXPECT_NEAR(y(i, f), std::sin(M_PI * z), 1e-14);
      EXPECT_NEAR(layer.slope()(i, f), M_PI * std::cos(M_PI * z), 1e-13);
    }
  EXPECT_EQ(net.named_parameters()[0].name, "0.linear.weight");
  EXPECT_EQ(net.named_parameters()[1].name, "0.linear.bias");
}

// L = sum_ij G_ij y_ij with a fixed random G: every output counts differently.
double loss(Network<double>& net, const MatrixD& x, const MatrixD& g) {
  return (net.forward(x).array() * g.array()).sum();
}

class FourierGradients : public ::testing::TestWithParam<bool> {};

TEST_P(FourierGradients, MatchCentralDifferencesForWeightsBiasAndInput) {
  const bool frozen = GetParam();
  // In an MLP so the gradient reaching the layer is not constant; scale 1 so that z varies.
  MlpSpec spec{3, {6}, 2, ActivationKind::kTanh, false, {}};
  spec.fourier = {frozen ? FeatureKind::kRff : FeatureKind::kLff, 7, 3.0};
  auto net = make_mlp<double>(spec);
  std::mt19937_64 rng(2);
  net.initialize(Init::kPyTorchDefault, rng);
  const MatrixD x = MatrixD::Random(5, 3), g = MatrixD::Random(5, 2);
  net.zero_grad();
  net.forward(x);
  net.backward(g, true, true);
  const VectorD analytic = net.gradients();
  const MatrixD analytic_input = net.input_gradient();
  const double h = 1e-6;
  const std::size_t w_size = 7 * 3;
  double worst = 0;
  for (Eigen::Index i = 0; i < analytic.size(); ++i) {
    auto theta = net.parameters();
    const double saved = theta[i];
    theta[i] = saved + h;
    const double up = loss(net, x, g);
    theta[i] = saved - h;
    const double down = loss(net, x, g);
    theta[i] = saved;
    // A frozen W still changes the output, but its gradient is zero by definition.
    const double numeric = frozen && std::size_t(i) < w_size ? 0.0 : (up - down) / (2 * h);
    worst = std::max(worst, std::abs(numeric - analytic[i]));
  }
  EXPECT_LT(worst, 1e-7);
  if (frozen) {
    EXPECT_EQ(analytic.head(Eigen::Index(w_size)).cwiseAbs().maxCoeff(), 0.0);
  }
  double worst_input = 0;
  for (Eigen::Index r = 0; r < x.rows(); ++r)
    for (Eigen::Index c = 0; c < x.cols(); ++c) {
      MatrixD xp = x, xm = x;
      xp(r, c) += h;
      xm(r, c) -= h;
      const double numeric = (loss(net, xp, g) - loss(net, xm, g)) / (2 * h);
      worst_input = std::max(worst_input, std::abs(numeric - analytic_input(r, c)));
    }
  EXPECT_LT(worst_input, 1e-7);

  // Rows alone give the same input gradients as the whole batch.
  const RowIndices rows{3, 0};
  MatrixD g_rows(2, 2);
  g_rows << g.row(3), g.row(0);
  net.forward(x);
  const MatrixD by_rows = net.input_gradient_of_rows(rows, g_rows);
  MatrixD g_masked = MatrixD::Zero(5, 2);
  g_masked.row(3) = g.row(3);
  g_masked.row(0) = g.row(0);
  net.backward(g_masked, false, true);
  EXPECT_LT((by_rows.row(0) - net.input_gradient().row(3)).norm(), 1e-12);
  EXPECT_LT((by_rows.row(1) - net.input_gradient().row(0)).norm(), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(LffAndRff, FourierGradients, ::testing::Values(false, true));

// W ~ N(0, (scale / inputs)^2), c ~ U(-1, 1): sample means and variances within 5 standard errors
// (a correct draw fails with probability ~1e-6; a wrong scale, or scale / sqrt(inputs), by far).
TEST(Fourier, InitialDistributionIsFfns) {
  const int in = 30, features = 1200;
  const double scale = 3e-3;
  auto net = fourier_net(in, features, scale, false);
  std::mt19937_64 rng(3);
  net.initialize(Init::kOrthogonal, rng);
  const auto& layer = static_cast<const FourierFeatures<double>&>(net.layer(0));
  const ConstVectorMap<double> w(layer.weight(), features * in), c(layer.bias(), features);
  const double n = double(w.size()), sd = scale / in;
  EXPECT_LT(std::abs(w.mean()), 5 * sd / std::sqrt(n));
  const double var = (w.array() - w.mean()).square().sum() / (n - 1);
  // Var of the sample variance of a normal: 2 sd^4 / (n - 1).
  EXPECT_LT(std::abs(var - sd * sd), 5 * std::sqrt(2.0 / (n - 1)) * sd * sd);
  const double m = double(features);
  EXPECT_LT(std::abs(c.mean()), 5 * std::sqrt(1.0 / 3 / m));
  const double c_var = (c.array() - c.mean()).square().sum() / (m - 1);
  // U(-1, 1): variance 1/3, fourth central moment 1/5.
  EXPECT_LT(std::abs(c_var - 1.0 / 3), 5 * std::sqrt((1.0 / 5 - 1.0 / 9) / m));
  EXPECT_LE(c.cwiseAbs().maxCoeff(), 1.0);
}

TEST(Fourier, FrozenWeightNeverMovesUnderAdam) {
  MlpSpec spec{4, {8}, 1, ActivationKind::kReLU, false, {}};
  spec.fourier = {FeatureKind::kRff, 12, 1.0};
  auto net = make_mlp<float>(spec);
  std::mt19937_64 rng(4);
  net.initialize(Init::kOrthogonal, rng);
  const VectorF before = net.parameters();
  Adam<float> adam(net.num_parameters(), 1e-2);
  const MatrixF x = MatrixF::Random(16, 4);
  for (int step = 0; step < 20; ++step) {
    net.forward(x);
    net.backward(MatrixF::Ones(16, 1), true, false, /*accumulate=*/false);
    adam.step(net.parameters(), std::as_const(net).gradients());
  }
  const Eigen::Index w = 12 * 4;
  EXPECT_EQ(net.parameters().head(w), before.head(w));
  EXPECT_GT((net.parameters().segment(w, 12) - before.segment(w, 12)).cwiseAbs().maxCoeff(), 1e-3)
      << "c is trained";
  EXPECT_GT((net.parameters().tail(net.parameters().size() - w - 12) -
             before.tail(before.size() - w - 12))
                .cwiseAbs()
                .maxCoeff(),
            1e-3);
  // zero_frozen zeroes exactly W's entries.
  VectorF u = VectorF::Ones(Eigen::Index(net.num_parameters()));
  net.zero_frozen(u);
  EXPECT_EQ(u.head(w).cwiseAbs().maxCoeff(), 0.f);
  EXPECT_EQ(u.tail(u.size() - w).minCoeff(), 1.f);
}

TEST(Fourier, MlpPutsTheLayerFirstWithFfnsNames) {
  MlpSpec spec{30, {1024, 1024}, 1, ActivationKind::kReLU, false, {}};
  spec.fourier = {FeatureKind::kLff, 1200, 1e-3};
  const auto net = make_mlp<float>(spec);
  EXPECT_EQ(net.describe(),
            "lff(30,1200) linear(1200,1024) relu linear(1024,1024) relu linear(1024,1)");
  const auto params = net.named_parameters("Q1.");
  ASSERT_EQ(params.size(), 8u);
  EXPECT_EQ(params[0].name, "Q1.fourier.linear.weight");
  EXPECT_EQ(params[1].name, "Q1.fourier.linear.bias");
  EXPECT_EQ(params[2].name, "Q1.0.weight");
  EXPECT_EQ(params[4].name, "Q1.2.weight");
  EXPECT_EQ(params[6].name, "Q1.4.weight");
}

TEST(Fourier, BadSizesAndScalesAreRefused) {
  EXPECT_THROW(FourierFeatures<float>(3, 0, 1.0, false), std::invalid_argument);
  EXPECT_THROW(FourierFeatures<float>(0, 4, 1.0, false), std::invalid_argument);
  EXPECT_THROW(FourierFeatures<float>(3, 4, 0.0, false), std::invalid_argument);
  EXPECT_THROW(FourierFeatures<float>(3, 4, -1e-3, false), std::invalid_argument);
  EXPECT_THROW(FourierFeatures<float>(3, 4, std::nan(""), false), std::invalid_argument);
  EXPECT_THROW(parse_features("fourier"), std::invalid_argument);
  EXPECT_EQ(parse_features("rff"), FeatureKind::kRff);
}

TEST(Fourier, NoAllocationAfterWarmUp) {
  MlpSpec spec{30, {64}, 1, ActivationKind::kReLU, false, {}};
  spec.fourier = {FeatureKind::kLff, 1200, 1e-3};
  auto net = make_mlp<float>(spec);
  std::mt19937_64 rng(5);
  net.initialize(Init::kOrthogonal, rng);
  const MatrixF x = MatrixF::Random(256, 30), g = MatrixF::Random(256, 1);
  const RowIndices rows{5, 1, 200};
  const MatrixF g_rows = MatrixF::Random(3, 1);
  auto pass = [&] {
    net.forward(x);
    net.backward(g, true, true, false);
    net.input_gradient_of_rows(rows, g_rows);
  };
  pass();
  EXPECT_EQ(support::allocations_during(pass), 0u);
}

}  // namespace
}  // namespace ntk_sac::nn
