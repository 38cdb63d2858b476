// Pretraining and the NTK tools on Fourier-feature critics (FFN's LFF, and RFF with W frozen): the
// closed-form NTK against J J^T, forward-mode directional derivatives, J_SUR's gradient against
// central differences, and Algorithm 1 from a Fourier critic file.
#include <gtest/gtest.h>

#include <random>

#include "common/scratch_dir.h"
#include "ntk_sac/nn/init.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/pretrain/objective.h"
#include "ntk_sac/pretrain/pretrainer.h"
#include "toy_experience.h"

namespace ntk_sac::pretrain {
namespace {

// A head as FFN builds it, small: Fourier features, two hidden layers, one output. Scale 2 so
// that z = W x + c varies over the inputs (FFN's 1e-3 makes the features nearly constant).
template <typename T>
nn::Network<T> fourier_head(nn::FeatureKind kind, std::uint64_t seed = 3) {
  nn::MlpSpec spec{4, {6, 5}, 1, nn::ActivationKind::kReLU, false, {}};
  spec.fourier = {kind, 9, 2.0};
  auto net = nn::make_mlp<T>(spec);
  std::mt19937_64 rng(seed);
  net.initialize(nn::Init::kPyTorchDefault, rng);
  return net;
}

class FourierNtk : public ::testing::TestWithParam<nn::FeatureKind> {};

TEST_P(FourierNtk, ClosedFormMatchesGramOfPerSampleGradients) {
  auto net = fourier_head<double>(GetParam());
  const nn::MatrixD x = nn::MatrixD::Random(10, 4);
  const nn::MatrixD fast = ntk(net, x);
  const nn::MatrixD gram = ntk_naive(net, x);
  EXPECT_LT((fast - gram).cwiseAbs().maxCoeff(), 1e-12 * gram.cwiseAbs().maxCoeff());
  // W's share of the kernel: present for LFF, absent for RFF (a frozen W is not trained).
  const nn::MatrixD j = per_sample_gradients(net, x);
  const double w_share = j.leftCols(9 * 4).squaredNorm();
  if (GetParam() == nn::FeatureKind::kRff)
    EXPECT_EQ(w_share, 0.0);
  else
    EXPECT_GT(w_share, 1e-3 * j.squaredNorm());

  auto f = fourier_head<float>(GetParam());
  const nn::MatrixF xf = x.cast<float>();
  const nn::MatrixD fast_f = ntk(f, xf);
  const nn::MatrixD gram_f = ntk_naive(f, xf);
  EXPECT_LT((fast_f - gram_f).cwiseAbs().maxCoeff(), 1e-5 * gram_f.cwiseAbs().maxCoeff());
}

TEST_P(FourierNtk, ForwardModeDirectionalDerivativeMatchesPerSampleGradients) {
  auto net = fourier_head<double>(GetParam());
  const nn::MatrixD x = nn::MatrixD::Random(6, 4);
  const nn::VectorD u = nn::VectorD::Random(Eigen::Index(net.num_parameters()));
  const nn::VectorD jvp = directional_derivative(net, x, u);
  const nn::VectorD ref = per_sample_gradients(net, x) * u;
  EXPECT_LT((jvp - ref).cwiseAbs().maxCoeff(), 1e-12 * ref.cwiseAbs().maxCoeff());
}

INSTANTIATE_TEST_SUITE_P(LffAndRff, FourierNtk,
                         ::testing::Values(nn::FeatureKind::kLff, nn::FeatureKind::kRff));

double surrogate_value(const nn::Network<double>& net, const nn::MatrixD& x2, const nn::VectorD& u,
                       const ObjectiveCoefficients& c) {
  nn::Network<double> copy(net);
  SurrogateObjective<double> obj(copy);
  nn::VectorD g;
  return obj.evaluate(copy, x2, u, c, g);
}

TEST_P(FourierNtk, SurrogateGradientMatchesCentralDifferences) {
  auto net = fourier_head<double>(GetParam());
  const nn::MatrixD x2 = nn::MatrixD::Random(2 * 6, 4);
  std::mt19937_64 rng(9);
  nn::VectorD u(Eigen::Index(net.num_parameters()));
  nn::normal_(u.data(), std::size_t(u.size()), rng);
  net.zero_frozen(u);  // as Algorithm 1 draws it
  const ObjectiveCoefficients c{1.5, 0.7, 1e-3};
  SurrogateObjective<double> obj(net);
  nn::VectorD grad;
  obj.evaluate(net, x2, u, c, grad);
  const bool frozen = GetParam() == nn::FeatureKind::kRff;
  const Eigen::Index w_size = 9 * 4;
  const double h = 1e-6, scale = grad.cwiseAbs().maxCoeff();
  double worst = 0;
  for (Eigen::Index i = 0; i < grad.size(); ++i) {
    if (frozen && i < w_size) {
      EXPECT_EQ(grad[i], 0.0);  // never trained, so never ascended
      continue;
    }
    nn::Network<double> p(net), m(net);
    p.parameters()[i] += h;
    m.parameters()[i] -= h;
    const double numeric = (surrogate_value(p, x2, u, c) - surrogate_value(m, x2, u, c)) / (2 * h);
    worst = std::max(worst, std::abs(numeric - grad[i]));
  }
  EXPECT_LT(worst, 1e-5 * scale) << "max |grad| " << scale;
}

using test::toy_experience;

using FourierPretrainFiles = test::ScratchDirTest;

TEST_F(FourierPretrainFiles, AlgorithmOneRunsFromAFourierCriticFile) {
  const auto e = toy_experience(4, 40, 1);
  for (auto kind : {nn::FeatureKind::kLff, nn::FeatureKind::kRff}) {
    CriticSpec spec;
    spec.obs_dim = 3;
    spec.action_dim = 1;
    spec.hidden = {16, 16};
    spec.features = {kind, 40 * 4, 1.0};
    const std::string init = path("init.safetensors"), out = path("out.safetensors");
    save_critic(init, make_critic<float>(spec, 5));
    PretrainConfig cfg;
    cfg.init_path = init;
    cfg.out_path = out;
    cfg.epochs = 3;
    cfg.batch = 32;
    cfg.lr = 1e-8;  // as the small study; at 1e-6 this critic diverges in epoch 2
    cfg.probe_n = 12;
    cfg.seed = 2;
    const auto r = pretrain(e, cfg);
    ASSERT_TRUE(r.ok()) << r.message;
    const auto before = load_critic<double>(init), after = load_critic<double>(out);
    EXPECT_TRUE(after.spec == spec) << after.spec.describe();
    EXPECT_EQ(after.metadata.at("features"), nn::to_string(kind));
    for (int h = 0; h < 2; ++h) {
      const auto& b = before.q[std::size_t(h)].parameters();
      const auto& a = after.q[std::size_t(h)].parameters();
      const Eigen::Index w = 160 * 4;
      if (kind == nn::FeatureKind::kRff)
        EXPECT_EQ(a.head(w), b.head(w)) << "head " << h;
      else
        EXPECT_GT((a.head(w) - b.head(w)).cwiseAbs().maxCoeff(), 0.0) << "head " << h;
      EXPECT_GT((a.tail(a.size() - w) - b.tail(b.size() - w)).cwiseAbs().maxCoeff(), 0.0);
    }
    // The kernels it reports are the closed form's on the saved critic.
    auto head = after.q[0];
    nn::MatrixD probe = e.state_action.topRows(12).cast<double>();
    EXPECT_LT((ntk(head, probe) - ntk_naive(head, probe)).cwiseAbs().maxCoeff(),
              1e-9 * r.kernel_after[0].cwiseAbs().maxCoeff());
    EXPECT_EQ(r.kernel_after[0].rows(), 12);
  }
}

}  // namespace
}  // namespace ntk_sac::pretrain
