// The Jacobian-free NTK against the naive per-sample-gradient Gram matrix, forward-mode
// directional derivatives, and the kernel metrics on hand-made kernels.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <algorithm>
#include <random>

#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/pretrain/ntk.h"

namespace ntk_sac::pretrain {
namespace {

template <typename T>
nn::Network<T> tiny(nn::ActivationKind act, bool layer_norm, std::uint64_t seed = 3) {
  nn::MlpSpec spec{5, {7, 6}, 1, act, layer_norm};
  auto net = nn::make_mlp<T>(spec);
  std::mt19937_64 rng(seed);
  net.initialize(nn::Init::kPyTorchDefault, rng);
  // Off the trivial LayerNorm gain/bias so their gradient terms matter.
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (Eigen::Index i = 0; i < net.parameters().size(); ++i) net.parameters()[i] += T(u(g));
  return net;
}

struct Case {
  nn::ActivationKind act;
  bool layer_norm;
};

class FastNtk : public ::testing::TestWithParam<Case> {};

TEST_P(FastNtk, MatchesNaiveGramMatrixInDouble) {
  auto net = tiny<double>(GetParam().act, GetParam().layer_norm);
  nn::MatrixD x = nn::MatrixD::Random(9, 5);
  const nn::MatrixD fast = ntk(net, x);
  const nn::MatrixD naive = ntk_naive(net, x);
  ASSERT_EQ(fast.rows(), 9);
  EXPECT_LT((fast - naive).cwiseAbs().maxCoeff(), 1e-12 * naive.cwiseAbs().maxCoeff())
      << net.describe();
  EXPECT_LT((fast - fast.transpose()).cwiseAbs().maxCoeff(), 1e-12 * fast.cwiseAbs().maxCoeff());
}

TEST_P(FastNtk, MatchesNaiveGramMatrixInFloat) {
  auto net = tiny<float>(GetParam().act, GetParam().layer_norm);
  nn::MatrixF x = nn::MatrixF::Random(9, 5);
  const nn::MatrixD fast = ntk(net, x);
  const nn::MatrixD naive = ntk_naive(net, x);
  EXPECT_LT((fast - naive).cwiseAbs().maxCoeff(), 1e-5 * naive.cwiseAbs().maxCoeff());
}

INSTANTIATE_TEST_SUITE_P(Architectures, FastNtk,
                         ::testing::Values(Case{nn::ActivationKind::kReLU, false},
                                           Case{nn::ActivationKind::kTanh, false},
                                           Case{nn::ActivationKind::kReLU, true},
                                           Case{nn::ActivationKind::kTanh, true}));

TEST(FastNtk, DoesNotDisturbParameterGradients) {
  auto net = tiny<double>(nn::ActivationKind::kTanh, false);
  net.gradients().setConstant(0.5);
  ntk(net, nn::MatrixD::Random(4, 5).eval());
  EXPECT_EQ(net.gradients().minCoeff(), 0.5);
  EXPECT_EQ(net.gradients().maxCoeff(), 0.5);
}

TEST(DirectionalDerivative, ForwardModeMatchesPerSampleGradients) {
  for (auto act : {nn::ActivationKind::kReLU, nn::ActivationKind::kTanh}) {
    auto net = tiny<double>(act, false);
    nn::MatrixD x = nn::MatrixD::Random(6, 5);
    nn::VectorD u = nn::VectorD::Random(Eigen::Index(net.num_parameters()));
    const nn::VectorD jvp = directional_derivative(net, x, u);
    const nn::VectorD ref = per_sample_gradients(net, x) * u;
    EXPECT_LT((jvp - ref).cwiseAbs().maxCoeff(), 1e-12 * ref.cwiseAbs().maxCoeff());
  }
  // LayerNorm takes the per-sample-gradient path.
  auto ln = tiny<double>(nn::ActivationKind::kReLU, true);
  nn::MatrixD x = nn::MatrixD::Random(3, 5);
  nn::VectorD u = nn::VectorD::Random(Eigen::Index(ln.num_parameters()));
  EXPECT_LT((directional_derivative(ln, x, u) - per_sample_gradients(ln, x) * u).norm(), 1e-12);
}

TEST(NtkMetrics, Identity) {
  const auto m = ntk_metrics(nn::MatrixD::Identity(10, 10));
  EXPECT_EQ(m.n, 10);
  EXPECT_DOUBLE_EQ(m.mean_diagonal, 1);
  EXPECT_DOUBLE_EQ(m.mean_abs_off_diagonal, 0);
  EXPECT_DOUBLE_EQ(m.ratio, 0);
  EXPECT_DOUBLE_EQ(m.condition7_fraction, 1);
  EXPECT_EQ(m.effective_rank, 10);  // 9 of 10 equal eigenvalues hold 90% < 99%
}

TEST(NtkMetrics, AllOnesIsRankOneAndFailsCondition7) {
  const auto m = ntk_metrics(nn::MatrixD::Ones(8, 8));
  EXPECT_DOUBLE_EQ(m.mean_diagonal, 1);
  EXPECT_DOUBLE_EQ(m.mean_abs_off_diagonal, 1);
  EXPECT_DOUBLE_EQ(m.ratio, 1);
  EXPECT_DOUBLE_EQ(m.condition7_fraction, 0);
  EXPECT_EQ(m.effective_rank, 1);
}

TEST(NtkMetrics, Condition7RowByRowAndNegativeEntries) {
  // Rows 0-1: 1.99 * (3 * 0.1) = 0.597 <= 0.01 * 100: hold. Rows 2-3: 1.99 * (0.1+0.1+0.1+0.4)
  // = 1.393 > 1: fail. Negative entries count by magnitude.
  nn::MatrixD k = nn::MatrixD::Constant(4, 4, -0.1);
  k.diagonal().setConstant(100);
  k(2, 3) = k(3, 2) = 0.4;
  const auto m = ntk_metrics(k);
  EXPECT_DOUBLE_EQ(m.condition7_fraction, 0.5);
  EXPECT_NEAR(m.mean_abs_off_diagonal, (10 * 0.1 + 2 * 0.4) / 12, 1e-12);
  EXPECT_NEAR(m.ratio, m.mean_abs_off_diagonal / 100, 1e-12);
  // gamma = 0.5: (1.5) * 0.7 <= 50 holds everywhere.
  EXPECT_DOUBLE_EQ(ntk_metrics(k, 0.5).condition7_fraction, 1);
}

TEST(NtkMetrics, EffectiveRankOfKnownSpectrum) {
  // Eigenvalues 90, 9.5, 0.45, 0.05 (sum 100), none on a threshold: 99% is reached at k = 2
  // (99.5%), 99.9% at k = 3 (99.95%), 80% at k = 1, in a seeded random basis.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  nn::MatrixD a(4, 4);
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = normal(rng);
  const nn::MatrixD q = a.householderQr().householderQ();
  nn::VectorD ev(4);
  ev << 90, 9.5, 0.45, 0.05;
  const nn::MatrixD k = q * ev.asDiagonal() * q.transpose();
  EXPECT_EQ(ntk_metrics(k, 0.99, 0.2).effective_rank, 1);
  EXPECT_EQ(ntk_metrics(k, 0.99, 0.01).effective_rank, 2);
  EXPECT_EQ(ntk_metrics(k, 0.99, 0.001).effective_rank, 3);
  EXPECT_EQ(ntk_metrics(k, 0.99, 0.0001).effective_rank, 4);
}

TEST(Heatmap, ViridisEndpointsAndBrightnessRises) {
  unsigned char lo[3], hi[3];
  viridis(0, lo);
  viridis(1, hi);
  // matplotlib: viridis(0) = (68, 1, 84), viridis(1) = (253, 231, 37).
  EXPECT_NEAR(lo[0], 68, 4);
  EXPECT_NEAR(lo[1], 1, 4);
  EXPECT_NEAR(lo[2], 84, 4);
  EXPECT_NEAR(hi[0], 253, 4);
  EXPECT_NEAR(hi[1], 231, 4);
  EXPECT_NEAR(hi[2], 37, 8);
  // Viridis is designed so that lightness rises monotonically from 0 to 1.
  double previous = -1;
  for (int i = 0; i <= 20; ++i) {
    unsigned char c[3];
    viridis(i / 20.0, c);
    const double luma = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    EXPECT_GT(luma, previous) << "t = " << i / 20.0;
    previous = luma;
  }
}

// The pixels where two heatmaps differ: their bounding box and count.
struct Difference {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  int pixels = 0;
};

Difference difference(const tasks::Image& a, const tasks::Image& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  Difference d;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const std::size_t i = (std::size_t(y) * a.width + x) * 3;
      if (std::equal(&a.rgb[i], &a.rgb[i] + 3, &b.rgb[i])) continue;
      ++d.pixels;
      d.x0 = std::min(d.x0, x);
      d.y0 = std::min(d.y0, y);
      d.x1 = std::max(d.x1, x);
      d.y1 = std::max(d.y1, y);
    }
  return d;
}

TEST(Heatmap, PanelsSideBySideOneBlockPerEntryEachOnItsOwnScale) {
  const int n = 4, cell = 3;
  const nn::MatrixD identity = nn::MatrixD::Identity(n, n);
  nn::MatrixD swapped = identity;  // rows 0 and 1 swapped: entries (0..1, 0..1) change
  swapped.row(0).swap(swapped.row(1));
  const auto both = kernel_heatmap({identity, identity}, cell);
  // Changing the top-left 2 x 2 entries of one kernel changes a 2 cell x 2 cell block of pixels,
  // and nothing else: one block of cell x cell pixels per entry.
  const Difference first = difference(both, kernel_heatmap({swapped, identity}, cell));
  const Difference second = difference(both, kernel_heatmap({identity, swapped}, cell));
  for (const Difference& d : {first, second}) {
    EXPECT_EQ(d.pixels, (2 * cell) * (2 * cell));
    EXPECT_EQ(d.x1 - d.x0 + 1, 2 * cell);
    EXPECT_EQ(d.y1 - d.y0 + 1, 2 * cell);
  }
  // Side by side, in order, without overlap: the same rows, the second panel right of the first.
  EXPECT_EQ(first.y0, second.y0);
  EXPECT_GE(second.x0, first.x0 + n * cell);
  // Entry (0, 0) of the identity is its maximum (the top colour), (0, 1) its minimum.
  unsigned char lo[3], hi[3];
  viridis(0, lo);
  viridis(1, hi);
  auto px = [](const tasks::Image& img, int x, int y) {
    return &img.rgb[(std::size_t(y) * img.width + x) * 3];
  };
  EXPECT_TRUE(std::equal(hi, hi + 3, px(both, first.x0, first.y0)));
  EXPECT_TRUE(std::equal(lo, lo + 3, px(both, first.x0 + cell, first.y0)));
  // Each panel on its own scale: 5 I is drawn as I is.
  const auto scaled = kernel_heatmap({identity, 5 * identity}, cell);
  for (int y = 0; y < n * cell; ++y)
    for (int x = 0; x < n * cell; ++x)
      ASSERT_TRUE(std::equal(px(scaled, first.x0 + x, first.y0 + y),
                             px(scaled, first.x0 + x, first.y0 + y) + 3,
                             px(scaled, second.x0 + x, second.y0 + y)))
          << x << ", " << y;
}

}  // namespace
}  // namespace ntk_sac::pretrain
