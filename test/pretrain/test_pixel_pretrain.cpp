// Pretraining pixel critics: J_SUR's gradient over every parameter of a tiny conv critic against
// central differences, the conv NTK against J J^T, critic files the pixel agent starts from, and
// Algorithm 1 on a pixel experience moving the encoder too; bad input refused before any work.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "common/errors.h"
#include "common/scratch_dir.h"
#include "ntk_sac/nn/init.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/pretrain/pixel_critic.h"
#include "ntk_sac/pretrain/pretrainer.h"
#include "ntk_sac/sac/pixel_agent.h"

namespace ntk_sac::pretrain {
namespace {

namespace fs = std::filesystem;

// 2 frames of 7x7 RGB -> conv stride 2 (3x3) -> conv stride 1 (1x1) -> 3 features | 4 relu.
PixelCriticSpec tiny_spec() {
  PixelCriticSpec s;
  s.action_dim = 2;
  s.image_size = 7;
  s.frame_stack = 2;
  s.filters = 2;
  s.strides = {2, 1};
  s.feature_dim = 3;
  s.hidden = {4};
  return s;
}

// Every parameter nonzero (the delta-orthogonal init leaves most conv taps at 0).
template <typename T>
void randomise(PixelCritic<T>& c, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0, 0.5);
  for (Eigen::Index i = 0; i < c.parameters().size(); ++i) c.parameters()[i] = T(normal(rng));
}

template <typename T>
nn::Matrix<T> pixels(Eigen::Index rows, int size, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  nn::Matrix<T> m(rows, size);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = T(u(rng));
  return m;
}

TEST(PixelSurrogate, GradientOverEveryParameterMatchesCentralDifferences) {
  const auto spec = tiny_spec();
  PixelCritic<double> critic(spec);
  randomise(critic, 3);
  const Eigen::Index b = 5;
  const nn::MatrixD obs2 = pixels<double>(2 * b, spec.observation_size(), 4);
  const nn::MatrixD act2 = pixels<double>(2 * b, spec.action_dim, 5).array() * 2 - 1;
  std::mt19937_64 rng(9);
  nn::VectorD u(Eigen::Index(critic.num_parameters()));
  nn::normal_(u.data(), std::size_t(u.size()), rng);
  const ObjectiveCoefficients c{1.5, 0.7, 1e-3};  // a != b: both terms told apart
  PixelSurrogateObjective<double> objective(spec);
  nn::VectorD grad;
  objective.evaluate(critic, obs2, act2, u, c, grad);
  ASSERT_EQ(grad.size(), Eigen::Index(critic.num_parameters()));
  const nn::VectorD theta = critic.parameters();
  auto j_at = [&](const nn::VectorD& p) {
    critic.parameters() = p;
    nn::VectorD g;
    const auto j = objective.evaluate(critic, obs2, act2, u, c, g);
    return j[0] + j[1];
  };
  const double h = 1e-6;
  double worst = 0, scale = grad.cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    nn::VectorD p = theta, m = theta;
    p[i] += h;
    m[i] -= h;
    worst = std::max(worst, std::abs((j_at(p) - j_at(m)) / (2 * h) - grad[i]));
  }
  EXPECT_LT(worst, 1e-5 * scale) << "largest gradient entry " << scale;
  // The encoder (convolutions first) is trained: its part of the gradient is not zero.
  EXPECT_GT(grad.head(Eigen::Index(critic.encoder_parameters())).cwiseAbs().maxCoeff(),
            1e-3 * scale);
  EXPECT_GT(grad.head(2 * 6 * 9 + 2).cwiseAbs().maxCoeff(), 0);  // the first convolution's
}

TEST(PixelNtk, MatchesNaiveJacobianGramForBothHeads) {
  for (const bool in_double : {true, false}) {
    const auto spec = tiny_spec();
    const Eigen::Index n = 6;
    for (int k = 0; k < 2; ++k) {
      nn::MatrixD fast, naive;
      if (in_double) {
        PixelCritic<double> c(spec);
        randomise(c, 11);
        const auto obs = pixels<double>(n, spec.observation_size(), 12);
        const nn::MatrixD act = pixels<double>(n, spec.action_dim, 13);
        fast = pixel_ntk(c, k, obs, act);
        naive = pixel_ntk_naive(c, k, obs, act);
      } else {
        PixelCritic<float> c(spec);
        randomise(c, 11);
        const auto obs = pixels<float>(n, spec.observation_size(), 12);
        const nn::MatrixF act = pixels<float>(n, spec.action_dim, 13);
        fast = pixel_ntk(c, k, obs, act);
        naive = pixel_ntk_naive(c, k, obs, act);
      }
      ASSERT_EQ(fast.rows(), n);
      const double tol = (in_double ? 1e-10 : 1e-4) * naive.cwiseAbs().maxCoeff();
      EXPECT_LT((fast - naive).cwiseAbs().maxCoeff(), tol)
          << "head " << k << " double " << in_double;
    }
  }
}

using PixelFiles = test::ScratchDirTest;

// The critic's agent, with a batch and replay to update on.
sac::PixelSacConfig agent_config(const PixelCriticSpec& s) {
  sac::PixelSacConfig c = pixel_agent_config(s);
  c.batch_size = 2;
  c.replay_capacity = 8;
  return c;
}

std::map<std::string, std::vector<float>> tensors(const nn::SafeTensors& st) {
  std::map<std::string, std::vector<float>> out;
  for (const auto& [name, t] : st.tensors()) {
    std::vector<float> v(t.numel());
    st.read(name, t.shape, v.data());
    out[name] = v;
  }
  return out;
}

TEST_F(PixelFiles, FreshCriticIsTheAgentsAndItsFileStartsAPixelAgent) {
  const auto spec = tiny_spec();
  sac::PixelSacAgent agent(spec.action_dim, agent_config(spec), 7);
  nn::SafeTensors from_agent;
  agent.save_critic(from_agent);
  auto critic = make_pixel_critic<float>(spec, 7);
  critic->metadata["task"] = "cartpole_swingup";
  save_pixel_critic(path("c.safetensors"), *critic);
  const auto file = nn::load_safetensors(path("c.safetensors"));
  EXPECT_EQ(tensors(file), tensors(from_agent));  // same seed, same critic, same names
  EXPECT_EQ(file.meta("format"), "ntk_sac.pixel_critic");
  EXPECT_EQ(file.meta("task"), "cartpole_swingup");

  // Another seed's agent starts from the file: critic and target take it.
  randomise(*critic, 8);
  save_pixel_critic(path("r.safetensors"), *critic);
  sac::PixelSacAgent other(spec.action_dim, agent_config(spec), 99);
  other.load_critic(nn::load_safetensors(path("r.safetensors")));
  nn::SafeTensors after;
  other.save_critic(after);
  EXPECT_EQ(tensors(after), tensors(nn::load_safetensors(path("r.safetensors"))));
  EXPECT_EQ(other.target_parameters(), other.critic_parameters());
  // The actor's tied convolutions are the critic's.
  EXPECT_EQ(other.actor_conv_parameters(),
            other.critic_parameters().head(other.actor_conv_parameters().size()));
  const auto loaded = load_pixel_critic<double>(path("r.safetensors"));
  EXPECT_EQ(loaded->parameters().cast<float>(), critic->parameters());
  EXPECT_EQ(loaded->metadata.at("task"), "cartpole_swingup");
}

TEST_F(PixelFiles, StateAndPixelCriticFilesAreToldApart) {
  CriticSpec state;
  state.obs_dim = 5;
  state.action_dim = 1;
  state.hidden = {8};
  save_critic(path("state.safetensors"), make_critic<double>(state, 1));
  EXPECT_FALSE(is_pixel_critic_file(path("state.safetensors")));
  try {
    load_pixel_critic<float>(path("state.safetensors"));
    FAIL() << "a state critic loaded as a pixel critic";
  } catch (const nn::CheckpointError& e) {
    EXPECT_CONTAINS(e.what(), "not a pixel critic (a state critic of obs_dim 5)");
  }
  const auto spec = tiny_spec();
  sac::PixelSacAgent agent(spec.action_dim, agent_config(spec), 1);
  EXPECT_THROW(agent.load_critic(nn::load_safetensors(path("state.safetensors"))),
               nn::CheckpointError);
  // Another frame stack than the agent's.
  auto other = spec;
  other.frame_stack = 3;
  save_pixel_critic(path("stack3.safetensors"), *make_pixel_critic<float>(other, 1));
  try {
    agent.load_critic(nn::load_safetensors(path("stack3.safetensors")));
    FAIL() << "a critic of another frame stack was accepted";
  } catch (const nn::CheckpointError& e) {
    EXPECT_CONTAINS(e.what(), "frame_stack is 3 in the critic file, this agent has 2");
  }
}

// Two episodes of 6 steps with random frames, as a pixel bag reads.
PixelExperience tiny_experience(const PixelCriticSpec& spec) {
  std::vector<Transition> ts;
  std::vector<Frame> frames;
  std::mt19937_64 rng(31);
  for (std::uint32_t e = 0; e < 2; ++e)
    for (std::uint32_t s = 0; s <= 6; ++s) {
      Frame f;
      f.task = "cartpole_swingup";
      f.episode = e;
      f.step = s;
      f.width = f.height = spec.image_size;
      for (int i = 0; i < spec.image_size * spec.image_size * 3; ++i)
        f.rgb.push_back(std::uint8_t(rng() % 256));
      frames.push_back(f);
      if (s == 6) break;
      Transition t;
      t.task = "cartpole_swingup";
      t.episode = e;
      t.step = s;
      t.observation.assign(5, 0.f);
      t.next_observation.assign(5, 0.f);
      t.action = {float(int(rng() % 200) - 100) / 100.f, 0.5f};
      ts.push_back(t);
    }
  return make_pixel_experience(ts, frames, spec.frame_stack, spec.image_size);
}

TEST_F(PixelFiles, AlgorithmOneMovesEveryPartAndWritesAPixelCritic) {
  const auto spec = tiny_spec();
  const auto ex = tiny_experience(spec);
  ASSERT_EQ(ex.states.num_pairs(), 10);
  PretrainConfig cfg;
  cfg.hidden = spec.hidden;
  cfg.epochs = 2;
  cfg.batch = 4;
  cfg.lr = 1e-3;
  cfg.probe_n = 5;
  cfg.out_path = path("p.safetensors");
  // The default architecture but for the tiny encoder: go through an init file of it.
  save_pixel_critic(path("init.safetensors"), *make_pixel_critic<float>(spec, 2));
  cfg.init_path = path("init.safetensors");
  const auto r = pretrain_pixels(ex, cfg);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.steps, 2 * 3);  // 10 pairs in batches of 4: 3 steps an epoch, both heads at once
  EXPECT_EQ(r.history.size(), 3u);
  EXPECT_EQ(r.kernel_after[0].rows(), 5);
  const auto before = load_pixel_critic<float>(path("init.safetensors"));
  const auto after = load_pixel_critic<float>(path("p.safetensors"));
  const auto e = Eigen::Index(after->encoder_parameters());
  const Eigen::Index first_conv = 2 * 6 * 9 + 2;
  const nn::VectorF moved = after->parameters() - before->parameters();
  EXPECT_GT(moved.head(first_conv).cwiseAbs().maxCoeff(), 0) << "first convolution";
  EXPECT_GT(moved.head(e).cwiseAbs().maxCoeff(), 0) << "encoder";
  EXPECT_GT(moved.segment(Eigen::Index(after->head_offset(0)), 29).cwiseAbs().maxCoeff(), 0);
  EXPECT_GT(moved.tail(29).cwiseAbs().maxCoeff(), 0);
  EXPECT_EQ(after->metadata.at("pretrain.epochs_done"), "2");
  EXPECT_EQ(after->metadata.at("task"), "cartpole_swingup");
  // The NTK reported after is that of the file.
  const auto probe = probe_indices(ex.states, 5, 0);
  nn::MatrixF obs(5, ex.observation_size()), act(5, 2);
  for (int i = 0; i < 5; ++i) {
    ex.observation(probe[std::size_t(i)], obs.row(i).data());
    act.row(i) = ex.states.state_action.row(probe[std::size_t(i)]).tail(2);
  }
  EXPECT_LT((pixel_ntk(*after, 0, obs, act) - r.kernel_after[0]).cwiseAbs().maxCoeff(),
            1e-9 * r.kernel_after[0].cwiseAbs().maxCoeff());
  // A pixel agent starts from it.
  sac::PixelSacAgent agent(spec.action_dim, agent_config(spec), 5);
  agent.load_critic(nn::load_safetensors(path("p.safetensors")));
}

TEST_F(PixelFiles, StateCriticForPixelsAndPixelCriticForStatesAreRefusedBeforeWork) {
  const auto spec = tiny_spec();
  const auto ex = tiny_experience(spec);
  CriticSpec state;
  state.obs_dim = 5;
  state.action_dim = 2;
  state.hidden = {8};
  save_critic(path("state.safetensors"), make_critic<double>(state, 1));
  save_pixel_critic(path("pixel.safetensors"), *make_pixel_critic<float>(spec, 1));
  PretrainConfig cfg;
  cfg.out_path = path("out.safetensors");
  cfg.init_path = path("state.safetensors");
  try {
    pretrain_pixels(ex, cfg);
    FAIL() << "a state critic was pretrained on pixels";
  } catch (const std::invalid_argument& e) {
    EXPECT_CONTAINS(e.what(), "not a pixel critic (a state critic of obs_dim 5)");
  }
  cfg.init_path = path("pixel.safetensors");
  try {
    pretrain(ex.states, cfg);
    FAIL() << "a pixel critic was pretrained on states";
  } catch (const std::invalid_argument& e) {
    EXPECT_CONTAINS(e.what(), "a pixel critic (encoder + MLP); it pretrains on a pixel bag");
  }
  // Another frame stack than the experience's.
  auto other = spec;
  other.frame_stack = 3;
  save_pixel_critic(path("stack3.safetensors"), *make_pixel_critic<float>(other, 1));
  cfg.init_path = path("stack3.safetensors");
  try {
    pretrain_pixels(ex, cfg);
    FAIL() << "a critic of 3 frames was pretrained on stacks of 2";
  } catch (const std::invalid_argument& e) {
    EXPECT_CONTAINS(e.what(),
                    "pixel critic for 3 frames of 7x7 and action 2, the experience has 2");
  }
  cfg.init_path.clear();
  cfg.objective = Objective::kExact;
  EXPECT_THROW(pretrain_pixels(ex, cfg), std::invalid_argument);
  EXPECT_FALSE(fs::exists(path("out.safetensors")));  // nothing was written
}

}  // namespace
}  // namespace ntk_sac::pretrain
