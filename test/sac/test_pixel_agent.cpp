// Pixel SAC (SAC+AE) on a tiny encoder: the critic's, actor's and decoder's gradients against
// central differences of their losses, the tied convolutions, the target update, the
// reconstruction target, checkpoints and their bad input, no allocation per update.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/sac/critic.h"
#include "ntk_sac/sac/pixel_agent.h"
#include "ntk_sac/support/allocation_counter.h"

namespace ntk_sac::sac {
namespace {

constexpr int kAct = 2, kBatch = 4;

// 6x12x12 frame stacks -> convs 4x5x5, 4x3x3 -> 5 features; the decoder goes back to 6x12x12.
PixelSacConfig tiny_config() {
  PixelSacConfig c;
  c.image_size = 12;
  c.frame_stack = 2;
  c.filters = 4;
  c.strides = {2, 1};
  c.feature_dim = 5;
  c.hidden = {8, 8};
  c.batch_size = kBatch;
  c.replay_capacity = 64;
  c.init_steps = 0;
  return c;
}

struct Inputs {
  Batch batch;
  nn::MatrixF next_eps, eps, dequantise;
};

Inputs inputs(const PixelSacAgent& agent, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pixel(0, 255);
  std::uniform_real_distribution<float> u(0, 1);
  std::normal_distribution<float> g(0, 1);
  Inputs in;
  const int o = agent.observation_size();
  in.batch.resize(kBatch, o, kAct);
  for (auto* m : {&in.batch.obs, &in.batch.next_obs})
    for (Eigen::Index i = 0; i < m->size(); ++i) m->data()[i] = float(pixel(rng)) / 255.f;
  for (Eigen::Index i = 0; i < in.batch.action.size(); ++i)
    in.batch.action.data()[i] = 2 * u(rng) - 1;
  for (int i = 0; i < kBatch; ++i) {
    in.batch.reward(i, 0) = u(rng);
    in.batch.not_done(i, 0) = i == 0 ? 0.f : 1.f;
  }
  in.next_eps.resize(kBatch, kAct);
  in.eps.resize(kBatch, kAct);
  for (auto* m : {&in.next_eps, &in.eps})
    for (Eigen::Index i = 0; i < m->size(); ++i) m->data()[i] = g(rng);
  in.dequantise.resize(kBatch, o);
  for (Eigen::Index i = 0; i < in.dequantise.size(); ++i) in.dequantise.data()[i] = u(rng);
  return in;
}

// SAC-AE's zero biases and delta-orthogonal kernels put ReLU inputs at exactly 0 (a kink at the
// very point of a difference quotient): move every parameter a little off its initial value.
void jitter(PixelSacAgent& agent) {
  std::mt19937_64 rng(17);
  std::normal_distribution<float> g(0, 0.05f);
  for (auto v : {agent.critic_parameters(), agent.actor_parameters(), agent.decoder_parameters()})
    for (Eigen::Index i = 0; i < v.size(); ++i) v[i] += g(rng);
}

// d loss along a random unit direction in params[begin, end): the gradient's against a central
// difference of `loss`.
void expect_directional_derivative(nn::VectorMap<float> params, const nn::VectorF& grad,
                                   Eigen::Index begin, Eigen::Index end,
                                   const std::function<double()>& loss, const char* what) {
  std::mt19937_64 rng(std::uint64_t(begin * 31 + end));
  std::normal_distribution<double> g(0, 1);
  nn::VectorD v = nn::VectorD::Zero(params.size());
  for (Eigen::Index i = begin; i < end; ++i) v[i] = g(rng);
  v /= v.norm();
  const double analytic = grad.cast<double>().dot(v);
  const nn::VectorF saved = params;
  const double h = 2e-3;
  params = (saved.cast<double>() + h * v).cast<float>();
  const double up = loss();
  params = (saved.cast<double>() - h * v).cast<float>();
  const double down = loss();
  params = saved;
  const double numeric = (up - down) / (2 * h);
  EXPECT_NEAR(numeric, analytic, 0.02 * std::abs(analytic) + 2e-4) << what;
  EXPECT_GT(std::abs(analytic), 1e-4) << what << ": a vanishing gradient proves nothing";
}

TEST(PixelSacAgent, CriticGradientsMatchCentralDifferences) {
  PixelSacAgent agent(kAct, tiny_config(), 3);
  const Inputs in = inputs(agent, 1);
  jitter(agent);
  agent.compute_critic_target(in.batch, in.next_eps);  // y is a constant of the critic loss
  UpdateStats stats;
  agent.compute_critic_gradients(in.batch, stats);
  const nn::VectorF grad = agent.critic_gradients();
  auto loss = [&] {
    UpdateStats s;
    agent.compute_critic_gradients(in.batch, s);
    return s.critic_loss;
  };
  const auto convs = Eigen::Index(agent.conv_parameters()),
             encoder = Eigen::Index(agent.encoder_parameters()), all = grad.size();
  expect_directional_derivative(agent.critic_parameters(), grad, 0, convs, loss, "convs");
  expect_directional_derivative(agent.critic_parameters(), grad, convs, encoder, loss, "fc, ln");
  expect_directional_derivative(agent.critic_parameters(), grad, encoder, all, loss, "Q1, Q2");
}

TEST(PixelSacAgent, ActorGradientsMatchCentralDifferences) {
  PixelSacAgent agent(kAct, tiny_config(), 4);
  const Inputs in = inputs(agent, 2);
  jitter(agent);
  UpdateStats stats;
  const nn::VectorF critic_grads_before = agent.critic_gradients();
  agent.compute_actor_gradients(in.batch, in.eps, stats);
  const nn::VectorF grad = agent.actor_gradients();
  EXPECT_EQ(agent.critic_gradients(), critic_grads_before) << "the actor loss trains no critic";
  auto loss = [&] {
    UpdateStats s;
    agent.compute_actor_gradients(in.batch, in.eps, s);
    return s.actor_loss;
  };
  expect_directional_derivative(agent.actor_parameters(), grad, 0, grad.size(), loss, "actor");
  // The alpha loss alpha (-logpi - H) and its log_alpha gradient (equal for alpha = exp(.)).
  EXPECT_NEAR(stats.alpha_loss, agent.alpha() * (stats.entropy - agent.target_entropy()), 1e-6);
  EXPECT_DOUBLE_EQ(stats.alpha_grad, stats.alpha_loss);
}

TEST(PixelSacAgent, DecoderGradientsMatchCentralDifferences) {
  PixelSacConfig c = tiny_config();
  c.decoder_latent_lambda = 0.5;  // large enough for the latent penalty to show in the test
  PixelSacAgent agent(kAct, c, 5);
  const Inputs in = inputs(agent, 3);
  jitter(agent);
  PixelUpdateStats stats;
  agent.compute_decoder_gradients(in.batch, in.dequantise, false, stats);
  const nn::VectorF decoder_grad = agent.decoder_gradients();
  const auto encoder = Eigen::Index(agent.encoder_parameters());
  nn::VectorF encoder_grad = nn::VectorF::Zero(agent.critic_gradients().size());
  encoder_grad.head(encoder) = agent.critic_gradients().head(encoder);
  auto loss = [&] {
    PixelUpdateStats s;
    agent.compute_decoder_gradients(in.batch, in.dequantise, false, s);
    return s.reconstruction_loss + c.decoder_latent_lambda * s.latent_loss;
  };
  expect_directional_derivative(agent.decoder_parameters(), decoder_grad, 0, decoder_grad.size(),
                                loss, "decoder");
  expect_directional_derivative(agent.critic_parameters(), encoder_grad, 0, encoder, loss,
                                "encoder through the decoder");
}

// The decoder step after an actor step reuses the encoder pass the actor made on the same frames
// (the update's even steps): the gradients are those of a pass of its own, bit for bit.
TEST(PixelSacAgent, DecoderReusesTheActorsEncoderPass) {
  PixelSacAgent agent(kAct, tiny_config(), 5);
  const Inputs in = inputs(agent, 3), other = inputs(agent, 4);
  jitter(agent);
  PixelUpdateStats stats;
  agent.compute_critic_target(other.batch, other.next_eps);
  agent.compute_critic_gradients(other.batch, stats);  // leaves the encoder on other frames
  agent.compute_actor_gradients(in.batch, in.eps, stats);
  PixelUpdateStats reused, fresh;
  agent.compute_decoder_gradients(in.batch, in.dequantise, true, reused);
  const nn::VectorF decoder_grad = agent.decoder_gradients();
  const nn::VectorF critic_grad = agent.critic_gradients();
  agent.compute_critic_gradients(other.batch, stats);
  agent.compute_decoder_gradients(in.batch, in.dequantise, false, fresh);
  EXPECT_EQ(reused.reconstruction_loss, fresh.reconstruction_loss);
  EXPECT_EQ(reused.latent_loss, fresh.latent_loss);
  EXPECT_EQ(decoder_grad, agent.decoder_gradients());
  const auto encoder = Eigen::Index(agent.encoder_parameters());
  EXPECT_EQ(critic_grad.head(encoder), agent.critic_gradients().head(encoder));
}

// With a zero decoder the reconstruction is 0, so the loss is the mean square of the target:
// pytorch_sac_ae's preprocess_obs, floor(x / 8) / 32 + U / 32 - 0.5 of the bytes x.
TEST(PixelSacAgent, ReconstructionTargetIsFiveBitDequantisedObservation) {
  PixelSacAgent agent(kAct, tiny_config(), 6);
  const Inputs in = inputs(agent, 4);
  agent.decoder_parameters().setZero();
  PixelUpdateStats stats;
  agent.compute_decoder_gradients(in.batch, in.dequantise, false, stats);
  double sum = 0;
  for (Eigen::Index i = 0; i < in.batch.obs.size(); ++i) {
    const int x = int(std::lround(in.batch.obs.data()[i] * 255));
    const double t = std::floor(x / 8) / 32.0 + in.dequantise.data()[i] / 32.0 - 0.5;
    sum += t * t;
  }
  EXPECT_NEAR(stats.reconstruction_loss, sum / double(in.batch.obs.size()), 1e-6);
  EXPECT_GT(stats.latent_loss, 0);
}

TEST(PixelSacAgent, ActorConvolutionsAreTheCriticsBuffer) {
  PixelSacConfig c = tiny_config();
  c.decoder = false;
  c.actor_update_frequency = 1;
  c.critic_lr = 0;  // Adam with lr 0: the critic step moves nothing
  PixelSacAgent agent(kAct, c, 7);
  const Inputs in = inputs(agent, 5);
  ASSERT_EQ(agent.actor_conv_parameters().data(), agent.critic_parameters().data());
  ASSERT_EQ(std::size_t(agent.actor_conv_parameters().size()), agent.conv_parameters());
  const auto convs = Eigen::Index(agent.conv_parameters());
  const nn::VectorF conv_before = agent.critic_parameters().head(convs);
  const nn::VectorF actor_before = agent.actor_parameters();
  PixelUpdateStats stats;
  agent.update_on(in.batch, in.next_eps, in.eps, in.dequantise, 1, stats);
  ASSERT_TRUE(stats.actor_updated);
  EXPECT_NE(agent.actor_parameters(), actor_before) << "the actor step moved the actor";
  EXPECT_EQ(agent.critic_parameters().head(convs), conv_before) << "but not the convolutions";

  PixelSacConfig moving = c;
  moving.critic_lr = 1e-3;
  PixelSacAgent agent2(kAct, moving, 7);
  agent2.update_on(in.batch, in.next_eps, in.eps, in.dequantise, 1, stats);
  EXPECT_NE(agent2.critic_parameters().head(convs), conv_before) << "a critic step moves them";
  EXPECT_EQ(agent2.actor_conv_parameters(), agent2.critic_parameters().head(convs));
}

TEST(PixelSacAgent, TargetEncoderFollowsAtEncoderTauAndHeadsAtCriticTau) {
  const PixelSacConfig c = tiny_config();
  PixelSacAgent agent(kAct, c, 8);
  ASSERT_EQ(agent.target_parameters(), agent.critic_parameters());
  const nn::VectorF target_before = agent.target_parameters();
  std::mt19937_64 rng(9);
  std::normal_distribution<float> g(0, 1);
  for (Eigen::Index i = 0; i < agent.critic_parameters().size(); ++i)
    agent.critic_parameters()[i] += g(rng);
  const nn::VectorF critic = agent.critic_parameters();
  agent.soft_update_target();
  const auto e = Eigen::Index(agent.encoder_parameters());
  const nn::VectorF moved = agent.target_parameters() - target_before;
  const nn::VectorF gap = critic - target_before;
  EXPECT_LT((moved.head(e) - float(c.encoder_tau) * gap.head(e)).cwiseAbs().maxCoeff(), 1e-6);
  const auto q = moved.size() - e;
  EXPECT_LT((moved.tail(q) - float(c.critic_tau) * gap.tail(q)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(PixelSacAgent, CheckpointRoundTripsUnderPytorchSacAeNames) {
  PixelSacAgent agent(kAct, tiny_config(), 10);
  nn::SafeTensors st;
  st.source = "agent.safetensors";
  agent.save(st);
  for (const char* name :
       {"critic.encoder.convs.0.weight", "critic.encoder.convs.1.bias", "critic.encoder.fc.weight",
        "critic.encoder.ln.weight", "critic.Q1.trunk.0.weight", "critic.Q2.trunk.4.bias",
        "critic_target.encoder.convs.0.weight", "actor.encoder.convs.0.weight",
        "actor.encoder.ln.bias", "actor.trunk.4.weight", "decoder.fc.weight",
        "decoder.deconvs.0.weight", "decoder.deconvs.1.bias", "log_alpha"})
    EXPECT_EQ(st.tensors().count(name), 1u) << name;
  EXPECT_EQ(st.tensors().at("decoder.deconvs.1.weight").shape,
            (std::vector<std::int64_t>{4, 6, 3, 3}));  // ConvTranspose2d: [in, out, k, k]
  PixelSacAgent other(kAct, tiny_config(), 11);
  other.load(st);
  EXPECT_EQ(other.critic_parameters(), agent.critic_parameters());
  EXPECT_EQ(other.actor_parameters(), agent.actor_parameters());
  EXPECT_EQ(other.decoder_parameters(), agent.decoder_parameters());
  std::vector<float> obs(std::size_t(agent.observation_size()), 0.25f), a1(kAct), a2(kAct);
  agent.act(obs.data(), true, a1.data());
  other.act(obs.data(), true, a2.data());
  EXPECT_EQ(a1, a2);
}

TEST(PixelSacAgent, CheckpointOfAnotherFrameStackOrAStateCriticIsRefused) {
  PixelSacAgent agent(kAct, tiny_config(), 12);
  nn::SafeTensors st;
  st.source = "pixels.safetensors";
  agent.save(st);
  PixelSacConfig three = tiny_config();
  three.frame_stack = 3;
  PixelSacAgent stack3(kAct, three, 12);
  try {
    stack3.load(st);
    FAIL() << "loaded a frame stack of 2 into one of 3";
  } catch (const nn::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("frame_stack is 2 in the checkpoint, this agent has 3"),
              std::string::npos)
        << e.what();
  }
  // A state critic's file into the pixel agent, and the pixel agent's into a state critic.
  CriticSpec spec;
  spec.obs_dim = 5;
  spec.action_dim = kAct;
  spec.hidden = {8};
  nn::SafeTensors state;
  state.source = "state.safetensors";
  for (const auto& [k, v] : critic_metadata(spec)) state.metadata[k] = v;
  DoubleQCritic(spec).add_to(state);
  try {
    agent.load(state);
    FAIL() << "loaded a state critic";
  } catch (const nn::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("state critic of obs_dim 5"), std::string::npos)
        << e.what();
  }
  try {
    critic_spec_from_metadata(st);
    FAIL() << "read a pixel agent as a state critic";
  } catch (const nn::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("a pixel SAC agent (frame_stack 2"), std::string::npos)
        << e.what();
  }
}

TEST(PixelSacAgent, BadSettingsAreNamed) {
  PixelSacConfig c = tiny_config();
  c.image_size = 4;
  EXPECT_THROW(
      {
        try {
          PixelSacAgent(kAct, c, 1);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("image_size 4 is too small"), std::string::npos)
              << e.what();
          throw;
        }
      },
      std::invalid_argument);
}

// At SAC-AE's sizes (84x84 frame stacks of 3, batch 128): OpenBLAS's kernels for tiny products
// allocate on their own, so the tiny encoder above would measure OpenBLAS rather than the agent.
// oneDNN, which runs the float convolutions, allocates inside every execute (its argument map; its
// gemm-based kernels their scratch): so after warm-up the agent's updates must hold the heap
// steady, the same allocations in every update of a parity and next to nothing kept, not
// allocate nothing.
TEST(PixelSacAgent, UpdatesHoldTheHeapSteadyAfterWarmUp) {
  PixelSacConfig c;
  c.replay_capacity = 64;
  c.init_steps = 0;
  PixelSacAgent agent(kAct, c, 13);
  nn::set_num_threads(2);
  std::vector<std::uint8_t> frame(std::size_t(c.frame().size()), 7);
  const float action[kAct] = {0.1f, -0.2f};
  agent.replay().begin_episode(frame.data());
  for (int t = 0; t < 20; ++t) {
    frame.assign(frame.size(), std::uint8_t(t * 9));
    agent.replay().add(action, 0.5f, 1.f, frame.data());
  }
  std::vector<float> obs(std::size_t(agent.observation_size()), 0.5f), a(kAct);
  PixelUpdateStats stats;
  for (int step = 0; step < 3; ++step) {  // both parities: the actor updates every second step
    ASSERT_TRUE(agent.update(step, &stats));
    agent.act(obs.data(), false, a.data());
    agent.act(obs.data(), true, a.data());
  }
  auto two_updates = [&](int first) {
    return support::allocations_during([&] {
      for (int step = first; step < first + 2; ++step) {
        agent.update(step, &stats);
        agent.act(obs.data(), false, a.data());
      }
    });
  };
  const auto first = two_updates(3);  // the last of oneDNN's lazily made state, if any
  const std::size_t heap_before = support::heap_bytes();
  const auto second = two_updates(5), third = two_updates(7);
  // Measured: 0 to ~0.9 KB more on the heap per update (docs/sac.md), none of it ours. The bound
  // catches any buffer per update, which would be megabytes here.
  EXPECT_LT(support::heap_bytes(), heap_before + 16 * 1024);
  EXPECT_EQ(second, third);
  EXPECT_LE(second, first);
  EXPECT_TRUE(std::isfinite(stats.critic_loss) && std::isfinite(stats.reconstruction_loss));
}

}  // namespace
}  // namespace ntk_sac::sac
