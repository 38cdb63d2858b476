// One SAC update against a reference built by hand: the critic, actor and temperature losses
// computed from their formulas in double on a tiny network (weights read out of the agent), and
// the agent's gradients against central finite differences of those losses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "ntk_sac/sac/agent.h"

namespace ntk_sac::sac {
namespace {

using nn::MatrixD;
using nn::VectorD;

// A plain MLP in double: Linear layers (W [out, in], b) with an activation between them.
struct RefMlp {
  std::vector<MatrixD> w;
  std::vector<VectorD> b;
  bool tanh = false;
  // Reads the weights of `net` from a flat parameter vector laid out as net.named_parameters().
  static RefMlp from(const nn::Network<float>& net, const VectorD& flat, bool tanh) {
    RefMlp m;
    m.tanh = tanh;
    for (const auto& p : net.named_parameters()) {
      if (p.shape.size() == 2) {
        MatrixD w(p.shape[0], p.shape[1]);
        for (std::size_t i = 0; i < p.size; ++i) w.data()[i] = flat[Eigen::Index(p.offset + i)];
        m.w.push_back(w);
      } else {
        VectorD b(p.shape[0]);
        for (std::size_t i = 0; i < p.size; ++i)
          b[Eigen::Index(i)] = flat[Eigen::Index(p.offset + i)];
        m.b.push_back(b);
      }
    }
    return m;
  }
  VectorD operator()(const VectorD& x) const {
    VectorD h = x;
    for (std::size_t l = 0; l < w.size(); ++l) {
      h = w[l] * h + b[l];
      if (l + 1 < w.size()) h = tanh ? VectorD(h.array().tanh()) : VectorD(h.cwiseMax(0.0));
    }
    return h;
  }
};

struct Sample {
  VectorD action;
  double log_prob;
};

// a = tanh(mu + sigma eps), log pi from the textbook change of variables.
Sample squashed_sample(const VectorD& out, const VectorD& eps, double lo, double hi) {
  const Eigen::Index a = eps.size();
  Sample s{VectorD(a), 0.0};
  for (Eigen::Index j = 0; j < a; ++j) {
    const double mu = out[j], log_std = lo + 0.5 * (hi - lo) * (std::tanh(out[a + j]) + 1);
    const double sigma = std::exp(log_std), u = mu + sigma * eps[j];
    s.action[j] = std::tanh(u);
    s.log_prob += -0.5 * std::pow((u - mu) / sigma, 2) - std::log(sigma) -
                  0.5 * std::log(2 * M_PI) - std::log(1 - std::tanh(u) * std::tanh(u));
  }
  return s;
}

VectorD concat(const VectorD& x, const VectorD& y) {
  VectorD z(x.size() + y.size());
  z << x, y;
  return z;
}

template <typename V>
VectorD as_double(const V& v) {
  return v.template cast<double>();
}
VectorD row(const nn::MatrixF& m, int i) { return m.row(i).transpose().cast<double>(); }

class SacUpdate : public ::testing::TestWithParam<nn::ActivationKind> {
 protected:
  static constexpr int kObs = 3, kAct = 2, kBatch = 6;
  void SetUp() override {
    config.hidden = {5, 4};
    config.activation = GetParam();
    config.batch_size = kBatch;
    config.replay_capacity = 100;
    config.num_seed_steps = 0;
    agent = std::make_unique<SacAgent>(kObs, kAct, config, 7, 10);
    // Distinct online and target critics, and a temperature away from its initial value.
    std::mt19937_64 rng(11);
    std::normal_distribution<double> n01;
    for (auto& v : agent->critic_target().parameters()) v += float(0.05 * n01(rng));
    agent->set_log_alpha(float(std::log(0.3)));
    batch.resize(kBatch, kObs, kAct);
    next_eps.resize(kBatch, kAct);
    eps.resize(kBatch, kAct);
    auto fill = [&](nn::MatrixF& m, double scale) {
      for (int i = 0; i < m.size(); ++i) m.data()[i] = float(scale * n01(rng));
    };
    fill(batch.obs, 1.0);
    fill(batch.next_obs, 1.0);
    fill(batch.reward, 1.0);
    fill(next_eps, 1.0);
    fill(eps, 1.0);
    for (int i = 0; i < batch.action.size(); ++i)
      batch.action.data()[i] = float(std::tanh(n01(rng)));
    for (int i = 0; i < kBatch; ++i) batch.not_done(i, 0) = i == 2 ? 0.f : 1.f;
  }
  bool tanh() const { return GetParam() == nn::ActivationKind::kTanh; }
  RefMlp mlp(const nn::Network<float>& net, const VectorD& flat) const {
    return RefMlp::from(net, flat, tanh());
  }
  Sample actor_sample(const VectorD& actor_params, const VectorD& obs, const VectorD& noise) {
    const VectorD out = mlp(agent->actor().trunk(), actor_params)(obs);
    return squashed_sample(out, noise, -5, 2);
  }

  // Critic loss MSE(Q1, y) + MSE(Q2, y) as a function of the critic's parameters (Q1 then Q2).
  double critic_loss(const VectorD& critic_params) {
    const auto n1 = Eigen::Index(agent->critic().q1().num_parameters());
    const VectorD target = as_double(agent->critic_target().parameters());
    const VectorD actor = as_double(agent->actor().trunk().parameters());
    const RefMlp q1 = mlp(agent->critic().q1(), critic_params.head(n1));
    const RefMlp q2 = mlp(agent->critic().q2(), critic_params.tail(critic_params.size() - n1));
    const RefMlp t1 = mlp(agent->critic().q1(), target.head(n1));
    const RefMlp t2 = mlp(agent->critic().q2(), target.tail(target.size() - n1));
    const double alpha = std::exp(double(agent->log_alpha()));
    double loss = 0;
    for (int i = 0; i < kBatch; ++i) {
      const Sample next = actor_sample(actor, row(batch.next_obs, i), row(next_eps, i));
      const VectorD next_sa = concat(row(batch.next_obs, i), next.action);
      const double v = std::min(t1(next_sa)[0], t2(next_sa)[0]) - alpha * next.log_prob;
      const double y = batch.reward(i, 0) + batch.not_done(i, 0) * 0.99 * v;
      const VectorD sa = concat(row(batch.obs, i), row(batch.action, i));
      loss += (std::pow(q1(sa)[0] - y, 2) + std::pow(q2(sa)[0] - y, 2)) / kBatch;
    }
    return loss;
  }

  // Actor loss mean(alpha logpi - min(Q1, Q2)(s, a~)) as a function of the actor's parameters.
  double actor_loss(const VectorD& actor_params) {
    const auto n1 = Eigen::Index(agent->critic().q1().num_parameters());
    const VectorD critic = as_double(agent->critic().parameters());
    const RefMlp q1 = mlp(agent->critic().q1(), critic.head(n1));
    const RefMlp q2 = mlp(agent->critic().q2(), critic.tail(critic.size() - n1));
    const double alpha = std::exp(double(agent->log_alpha()));
    double loss = 0;
    for (int i = 0; i < kBatch; ++i) {
      const Sample s = actor_sample(actor_params, row(batch.obs, i), row(eps, i));
      const VectorD sa = concat(row(batch.obs, i), s.action);
      loss += (alpha * s.log_prob - std::min(q1(sa)[0], q2(sa)[0])) / kBatch;
    }
    return loss;
  }

  // Alpha loss mean(exp(log_alpha) (-logpi - H)) as a function of log_alpha.
  double alpha_loss(double log_alpha) {
    const VectorD actor = as_double(agent->actor().trunk().parameters());
    double loss = 0;
    for (int i = 0; i < kBatch; ++i) {
      const Sample s = actor_sample(actor, row(batch.obs, i), row(eps, i));
      loss += std::exp(log_alpha) * (-s.log_prob - agent->target_entropy()) / kBatch;
    }
    return loss;
  }

  template <typename Loss>
  void expect_gradient(Loss&& loss, const VectorD& at, nn::ConstVectorMap<float> grad,
                       const char* what) {
    ASSERT_EQ(at.size(), grad.size());
    const double h = 1e-6;
    int checked = 0;
    for (Eigen::Index i = 0; i < at.size(); ++i) {
      VectorD p = at, m = at;
      p[i] += h;
      m[i] -= h;
      const double fd = (loss(p) - loss(m)) / (2 * h);
      EXPECT_NEAR(grad[i], fd, 2e-4 + 2e-3 * std::abs(fd)) << what << " parameter " << i;
      checked += std::abs(fd) > 1e-6;
    }
    EXPECT_GT(checked, at.size() / 3) << what << ": most gradients should be non-zero";
  }

  SacConfig config;
  std::unique_ptr<SacAgent> agent;
  Batch batch;
  nn::MatrixF next_eps, eps;
};

TEST_P(SacUpdate, CriticLossAndGradientMatchReference) {
  UpdateStats stats;
  agent->compute_critic_gradients(batch, next_eps, stats);
  const VectorD theta = as_double(agent->critic().parameters());
  EXPECT_NEAR(stats.critic_loss, critic_loss(theta), 1e-5 * (1 + critic_loss(theta)));
  const nn::VectorF grad = agent->critic().gradients();
  expect_gradient([&](const VectorD& p) { return critic_loss(p); }, theta,
                  nn::ConstVectorMap<float>(grad.data(), grad.size()), "critic");
}

TEST_P(SacUpdate, ActorLossAndGradientMatchReferenceAndLeaveCriticGradientsAlone) {
  agent->critic().gradients().setConstant(123.f);
  UpdateStats stats;
  agent->compute_actor_gradients(batch, eps, stats);
  EXPECT_TRUE((agent->critic().gradients().array() == 123.f).all());
  const VectorD phi = as_double(agent->actor().trunk().parameters());
  EXPECT_NEAR(stats.actor_loss, actor_loss(phi), 1e-5 * (1 + std::abs(actor_loss(phi))));
  const nn::VectorF grad = agent->actor().trunk().gradients();
  expect_gradient([&](const VectorD& p) { return actor_loss(p); }, phi,
                  nn::ConstVectorMap<float>(grad.data(), grad.size()), "actor");
}

// Equal heads tie on every sample: each head then backpropagates every sample at half weight.
TEST_P(SacUpdate, ActorGradientWhenTheHeadsTieOnEverySample) {
  agent->critic().q2().parameters() = agent->critic().q1().parameters();
  UpdateStats stats;
  agent->compute_actor_gradients(batch, eps, stats);
  const VectorD phi = as_double(agent->actor().trunk().parameters());
  const nn::VectorF grad = agent->actor().trunk().gradients();
  expect_gradient([&](const VectorD& p) { return actor_loss(p); }, phi,
                  nn::ConstVectorMap<float>(grad.data(), grad.size()), "actor, tied heads");
}

TEST_P(SacUpdate, AlphaLossAndGradientMatchReference) {
  UpdateStats stats;
  agent->compute_actor_gradients(batch, eps, stats);
  const double la = agent->log_alpha();
  EXPECT_DOUBLE_EQ(agent->target_entropy(), -kAct);
  EXPECT_NEAR(stats.alpha_loss, alpha_loss(la), 1e-5 * (1 + std::abs(alpha_loss(la))));
  const double fd = (alpha_loss(la + 1e-6) - alpha_loss(la - 1e-6)) / 2e-6;
  EXPECT_NEAR(stats.alpha_grad, fd, 1e-5 * (1 + std::abs(fd)));
  EXPECT_NEAR(stats.entropy, alpha_loss(la) / std::exp(la) - kAct, 1e-4);  // -mean logpi
}

// Soft target update every second step: theta' <- 0.005 theta + 0.995 theta', else unchanged.
TEST_P(SacUpdate, TargetFollowsCriticEverySecondStep) {
  UpdateStats stats;
  const nn::VectorF target0 = agent->critic_target().parameters();
  agent->update_on(batch, next_eps, eps, 1, stats);
  EXPECT_FALSE(stats.target_updated);
  EXPECT_TRUE(stats.actor_updated);
  EXPECT_EQ(nn::VectorF(agent->critic_target().parameters()), target0);
  agent->update_on(batch, next_eps, eps, 2, stats);
  EXPECT_TRUE(stats.target_updated);
  const nn::VectorF theta = agent->critic().parameters();
  const nn::VectorF expected = 0.005f * theta + 0.995f * target0;
  EXPECT_LT((nn::VectorF(agent->critic_target().parameters()) - expected).cwiseAbs().maxCoeff(),
            1e-6f);
  EXPECT_GT((theta - target0).cwiseAbs().maxCoeff(), 1e-3f);
}

// The update changes parameters by Adam steps of lr 1e-4 on the gradients computed above.
TEST_P(SacUpdate, FirstAdamStepMovesEachParameterByAboutLr) {
  UpdateStats stats;
  const nn::VectorF critic0 = agent->critic().parameters();
  const float log_alpha0 = agent->log_alpha();
  agent->update_on(batch, next_eps, eps, 1, stats);
  const nn::VectorF step = nn::VectorF(agent->critic().parameters()) - critic0;
  // Adam's first step is lr * sign(g) wherever |g| >> eps.
  const nn::VectorF g = agent->critic().gradients();
  for (Eigen::Index i = 0; i < g.size(); ++i)
    if (std::abs(g[i]) > 1e-4f) {
      EXPECT_NEAR(step[i], g[i] > 0 ? -1e-4f : 1e-4f, 1e-6f) << i;
    }
  EXPECT_NEAR(agent->log_alpha() - log_alpha0, stats.alpha_grad > 0 ? -1e-4f : 1e-4f, 1e-6f);
}

INSTANTIATE_TEST_SUITE_P(Activations, SacUpdate,
                         ::testing::Values(nn::ActivationKind::kReLU, nn::ActivationKind::kTanh),
                         [](const auto& info) { return nn::to_string(info.param); });

TEST(SacConfig, DefaultsArePytorchSacs) {
  const SacConfig c;
  EXPECT_EQ(c.hidden, (std::vector<int>{1024, 1024}));
  EXPECT_EQ(c.batch_size, 1024);
  EXPECT_DOUBLE_EQ(c.discount, 0.99);
  EXPECT_DOUBLE_EQ(c.init_temperature, 0.1);
  EXPECT_DOUBLE_EQ(c.actor_lr, 1e-4);
  EXPECT_DOUBLE_EQ(c.critic_lr, 1e-4);
  EXPECT_DOUBLE_EQ(c.alpha_lr, 1e-4);
  EXPECT_DOUBLE_EQ(c.actor_beta1, 0.9);
  EXPECT_DOUBLE_EQ(c.critic_beta2, 0.999);
  EXPECT_DOUBLE_EQ(c.critic_tau, 0.005);
  EXPECT_EQ(c.actor_update_frequency, 1);
  EXPECT_EQ(c.critic_target_update_frequency, 2);
  EXPECT_EQ(c.replay_capacity, 1000000);
  EXPECT_EQ(c.num_seed_steps, 5000);
  EXPECT_DOUBLE_EQ(c.log_std_min, -5);
  EXPECT_DOUBLE_EQ(c.log_std_max, 2);
  EXPECT_TRUE(c.learnable_temperature);
  SacAgent agent(4, 3, c, 1, 1000);
  EXPECT_DOUBLE_EQ(agent.target_entropy(), -3);
  EXPECT_NEAR(agent.alpha(), 0.1, 1e-7);
  EXPECT_EQ(nn::VectorF(agent.critic().parameters()),
            nn::VectorF(agent.critic_target().parameters()));
}

// Kolmogorov-Smirnov distance of the samples from U[-1, 1].
double ks_distance_from_uniform(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const double n = double(x.size());
  double d = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = (x[i] + 1) / 2;  // the uniform CDF
    d = std::max({d, f - double(i) / n, double(i + 1) / n - f});
  }
  return d;
}

TEST(SacAgent, SeedStepsAreUniformAndUpdatesWaitForThem) {
  SacConfig c;
  c.hidden = {8};
  c.batch_size = 4;
  c.replay_capacity = 100;
  c.num_seed_steps = 2000;
  SacAgent agent(3, 2, c, 1, 10);
  float obs[3] = {0.1f, 0.2f, 0.3f}, action[2];
  std::vector<double> dims[2];
  for (int s = 0; s < c.num_seed_steps; ++s) {
    agent.explore(obs, s, action);
    for (int j = 0; j < 2; ++j) dims[j].push_back(action[j]);
    agent.observe(obs, action, 1.f, obs, false);
    ASSERT_FALSE(agent.update(s)) << "an update during seed step " << s;
  }
  EXPECT_TRUE(agent.update(c.num_seed_steps));
  // The same observation every step, yet the actions are U[-1, 1] in each dimension: KS distance
  // under the 0.1% critical value 1.95 / sqrt(n) (a policy's actions would be far from it).
  const double critical = 1.95 / std::sqrt(double(c.num_seed_steps));
  for (int j = 0; j < 2; ++j) {
    const double d = ks_distance_from_uniform(dims[j]);
    EXPECT_LT(d, critical) << "dimension " << j;
    EXPECT_GE(*std::min_element(dims[j].begin(), dims[j].end()), -1.0);
    EXPECT_LE(*std::max_element(dims[j].begin(), dims[j].end()), 1.0);
  }
  // And the two dimensions independent: their correlation within 4 standard errors of 0.
  double sxy = 0, sxx = 0, syy = 0;
  for (int s = 0; s < c.num_seed_steps; ++s) {
    sxy += dims[0][std::size_t(s)] * dims[1][std::size_t(s)];
    sxx += dims[0][std::size_t(s)] * dims[0][std::size_t(s)];
    syy += dims[1][std::size_t(s)] * dims[1][std::size_t(s)];
  }
  EXPECT_LT(std::abs(sxy / std::sqrt(sxx * syy)), 4 / std::sqrt(double(c.num_seed_steps)));
  // Deterministic actions are tanh(mu) and do not consume randomness.
  float a1[2], a2[2];
  agent.act(obs, true, a1);
  agent.act(obs, true, a2);
  EXPECT_EQ(a1[0], a2[0]);
}

TEST(SacAgent, SavedAsAWholeAgentWithPytorchSacsShapes) {
  SacConfig c;
  c.hidden = {8};
  c.replay_capacity = 10;
  SacAgent agent(3, 2, c, 1, 10);
  agent.set_log_alpha(-1.5f);
  nn::SafeTensors st;
  agent.save(st, false);
  EXPECT_EQ(st.metadata.at("format"), "ntk_sac.sac_agent");
  // pytorch_sac's log_alpha is torch.tensor(log(init_temperature)): 0-d.
  EXPECT_TRUE(st.tensors().at("log_alpha").shape.empty());
  SacAgent back(3, 2, c, 2, 10);
  back.load(st, false);
  EXPECT_EQ(back.log_alpha(), -1.5f);
  // A checkpoint of the earlier layout, log_alpha of shape [1], still loads.
  nn::SafeTensors old = st;
  const float value = -0.25f;
  old.add("log_alpha", {1}, &value);
  SacAgent from_old(3, 2, c, 3, 10);
  from_old.load(old, false);
  EXPECT_EQ(from_old.log_alpha(), -0.25f);
  // Any other shape is refused, naming the tensor and both shapes.
  nn::SafeTensors bad = st;
  const float two[2] = {0.f, 0.f};
  bad.add("log_alpha", {2}, two);
  try {
    from_old.load(bad, false);
    ADD_FAILURE() << "a log_alpha of shape [2] was accepted";
  } catch (const nn::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("tensor 'log_alpha' has shape [2], expected []"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace ntk_sac::sac
