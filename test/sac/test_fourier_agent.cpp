// Fourier-feature critics and actors (FFN) in the SAC agent: the settings (auto scale from the
// task preset, FFN's widths), critic files that carry the architecture, a training run on them,
// and the errors for files of the other architecture and for bad scales or widths.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "common/errors.h"
#include "common/scratch_dir.h"
#include "ntk_sac/nn/blas.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/settings.h"
#include "ntk_sac/sac/training_loop.h"
#include "ntk_sac/support/allocation_counter.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::sac {
namespace {
using test::error_of;
namespace fs = std::filesystem;

using test::fresh_dir;

TrainConfig tiny(const fs::path& out) {
  TrainConfig c;
  c.task = "cartpole_balance";
  c.steps = 400;
  c.seed = 3;
  c.out = out.string();
  c.eval_every = 400;
  c.eval_episodes = 1;
  c.log_every = 100;
  c.ntk_every = 100;
  c.ntk_probe = 8;
  c.threads = 1;
  c.sac.hidden = {16, 16};
  c.sac.batch_size = 16;
  c.sac.replay_capacity = 5000;
  c.sac.num_seed_steps = 200;
  c.sac.critic_features = nn::FeatureKind::kLff;
  c.sac.actor_features = nn::FeatureKind::kLff;
  c.sac.fourier_scale = 1e-2;
  return c;
}

TEST(FourierSettings, AutoScaleIsTheTaskPresetAndWidthsAreFfns) {
  TrainConfig c;
  c.task = "walker_run";
  find_setting("critic_features").set(c, "lff");
  find_setting("actor_features").set(c, "rff");
  EXPECT_TRUE(std::isnan(c.sac.fourier_scale));  // the default: auto
  resolve_fourier_scales(c);
  EXPECT_EQ(c.sac.fourier_scale, 1e-3);  // FFN's walker-run, with a target network
  EXPECT_EQ(c.sac.actor_fourier_scale, 1e-3);
  c.validate();
  // FFN's walker_run widths: critic 1200 on obs 24 + action 6, actor 960 on obs 24.
  const CriticSpec critic = make_critic_spec(24, 6, c.sac);
  EXPECT_EQ(critic.features.width, 1200);
  EXPECT_EQ(critic.mlp().fourier.scale, 1e-3);
  const ActorSpec actor = make_actor_spec(24, 6, c.sac);
  EXPECT_EQ(actor.features.width, 960);
  EXPECT_EQ(actor.features.kind, nn::FeatureKind::kRff);

  TrainConfig hop;
  hop.task = "hopper_hop";
  hop.sac.critic_features = nn::FeatureKind::kLff;
  hop.sac.actor_fourier_scale = 5e-4;  // given: kept
  hop.sac.actor_features = nn::FeatureKind::kLff;
  resolve_fourier_scales(hop);
  EXPECT_EQ(hop.sac.fourier_scale, 3e-3);
  EXPECT_EQ(hop.sac.actor_fourier_scale, 5e-4);
  // Without Fourier features nothing is resolved, and no preset is needed.
  TrainConfig plain;
  plain.task = "cartpole_balance";
  resolve_fourier_scales(plain);
  EXPECT_TRUE(std::isnan(plain.sac.fourier_scale));
  plain.validate();
}

TEST(FourierSettings, BadScalesWidthsAndMissingPresetsAreNamed) {
  TrainConfig c;
  EXPECT_NE(error_of([&] { find_setting("fourier_scale").set(c, "x"); }).find("fourier_scale"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              find_setting("critic_features").set(c, "fourier");
            }).find("expected none, lff or rff"),
            std::string::npos);
  c = tiny("");
  c.sac.fourier_scale = 0;
  EXPECT_NE(error_of([&] { c.validate(); }).find("fourier_scale: must be positive or auto (got 0)"),
            std::string::npos);
  c = tiny("");
  c.sac.actor_fourier_scale = -1;
  EXPECT_NE(error_of([&] { c.validate(); }).find("actor_fourier_scale: must be positive or auto"),
            std::string::npos);
  c = tiny("");
  c.sac.fourier_width = -4;
  EXPECT_NE(error_of([&] { c.validate(); }).find("fourier_width: must be >= 0 (got -4)"),
            std::string::npos);
  c = tiny("");
  c.sac.actor_fourier_width = -1;
  EXPECT_NE(error_of([&] { c.validate(); }).find("actor_fourier_width: must be >= 0"),
            std::string::npos);
  c = tiny("");
  c.sac.fourier_scale = std::nan("");  // auto, and cartpole has no FFN scale
  EXPECT_NE(error_of([&] {
              c.validate();
            }).find("fourier_scale: auto, but there is no FFN scale for task 'cartpole_balance'"),
            std::string::npos);
  // The agent alone cannot resolve auto.
  EXPECT_NE(error_of([&] {
              SacAgent agent(5, 1, c.sac, 1, 1000);
            }).find("fourier_scale: auto is FFN's scale for the task"),
            std::string::npos);
  // A training run refuses all of these before it makes its directory.
  const fs::path dir = fresh_dir("bad");
  const auto task = tasks::make_task("cartpole_balance");
  c.out = dir.string();
  EXPECT_NE(error_of([&] {
              TrainingLoop loop(c, shape_of(*task, "cartpole_balance", 1));
            }).find("no FFN scale"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir));
}

TEST(FourierCritic, FilesCarryTheArchitecture) {
  const fs::path dir = fresh_dir("files");
  fs::create_directories(dir);
  const CriticSpec spec = make_critic_spec(5, 1, tiny("").sac);
  EXPECT_EQ(spec.describe(), "obs 5, action 1, lff 240, hidden 16,16, relu");
  DoubleQCritic critic(spec);
  std::mt19937_64 rng(7);
  critic.initialize(rng);
  const std::string path = (dir / "lff.safetensors").string();
  save_critic(path, critic);
  const nn::SafeTensors st = nn::load_safetensors(path);
  EXPECT_EQ(st.meta("features"), "lff");
  EXPECT_EQ(st.meta("fourier_width"), "240");
  EXPECT_EQ(std::stod(st.meta("fourier_scale")), 1e-2);
  EXPECT_TRUE(st.contains("Q1.fourier.linear.weight"));
  EXPECT_TRUE(st.contains("Q2.fourier.linear.bias"));
  EXPECT_TRUE(st.contains("Q1.0.weight"));
  const DoubleQCritic back = load_critic(path);
  EXPECT_EQ(back.spec(), spec);
  EXPECT_EQ(nn::VectorF(back.parameters()), nn::VectorF(critic.parameters()));

  // The other architecture: a plain file for a Fourier run and the reverse, and LFF for RFF.
  CriticSpec plain = spec;
  plain.features = {};
  const std::string plain_path = (dir / "plain.safetensors").string();
  save_critic(plain_path, DoubleQCritic(plain));
  EXPECT_NE(error_of([&] { check_critic_file(plain_path, spec); })
                .find("critic is obs 5, action 1, hidden 16,16, relu; this run needs obs 5, "
                      "action 1, lff 240, hidden 16,16, relu"),
            std::string::npos);
  EXPECT_NE(error_of([&] { check_critic_file(path, plain); })
                .find("critic is obs 5, action 1, lff 240, hidden 16,16, relu; this run needs obs "
                      "5, action 1, hidden 16,16, relu"),
            std::string::npos);
  CriticSpec rff = spec;
  rff.features.kind = nn::FeatureKind::kRff;
  EXPECT_NE(error_of([&] { check_critic_file(path, rff); }).find("rff 240"), std::string::npos);
  CriticSpec wider = spec;
  wider.features.width = 300;
  EXPECT_NE(error_of([&] { check_critic_file(path, wider); }).find("lff 300"), std::string::npos);
  // Another scale is the same architecture: it only drew the initial W.
  CriticSpec rescaled = spec;
  rescaled.features.scale = 5.0;
  check_critic_file(path, rescaled);

  // Through a training run: refused before the run directory exists.
  const auto task = tasks::make_task("cartpole_balance");
  TrainConfig c = tiny(dir / "run");
  c.critic_init = plain_path;
  EXPECT_NE(error_of([&] {
              TrainingLoop loop(c, shape_of(*task, "cartpole_balance", 1));
            }).find("this run needs obs 5, action 1, lff 240"),
            std::string::npos);
  TrainConfig p = tiny(dir / "run");
  p.sac.critic_features = nn::FeatureKind::kNone;
  p.critic_init = path;
  EXPECT_NE(error_of([&] {
              TrainingLoop loop(p, shape_of(*task, "cartpole_balance", 1));
            }).find("critic is obs 5, action 1, lff 240"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "run"));
  fs::remove_all(dir);
}

TEST(FourierCritic, TrainsEndToEndAndActsAsItsBatchForward) {
  const fs::path dir = fresh_dir("train");
  const auto task = tasks::make_task("cartpole_balance");
  TrainConfig c = tiny(dir);
  c.sac.actor_features = nn::FeatureKind::kRff;
  c.sac.actor_fourier_width = 50;
  TrainingLoop loop(c, shape_of(*task, "cartpole_balance", 1));
  const SacAgent& agent = loop.agent();
  // The frozen actor W as initialised, to see that 200 updates leave it.
  const nn::VectorF actor_w = agent.actor().trunk().parameters().head(50 * 5);
  const nn::VectorF critic_start = agent.critic().parameters();
  ASSERT_TRUE(run_in_process(loop, *task));
  EXPECT_EQ(agent.actor().trunk().describe().substr(0, 9), "rff(5,50)");
  EXPECT_EQ(nn::VectorF(agent.actor().trunk().parameters().head(50 * 5)), actor_w);
  EXPECT_GT((nn::VectorF(agent.critic().parameters()) - critic_start).cwiseAbs().maxCoeff(), 0.f);
  EXPECT_TRUE(std::isfinite(loop.last_eval()->mean()));
  EXPECT_EQ(
      critic_spec_from_metadata(nn::load_safetensors((dir / "critic_init.safetensors").string()))
          .features.width,
      240);
  EXPECT_TRUE(fs::exists(dir / "ntk.csv"));  // the NTK monitor on a Fourier critic

  // act() (one observation, its own path) equals the trunk's batch forward.
  nn::MatrixF obs = nn::MatrixF::Random(1, 5);
  std::vector<float> action(1);
  loop.agent().act(obs.data(), true, action.data());
  nn::Network<float> trunk = agent.actor().trunk();
  EXPECT_NEAR(action[0], std::tanh(trunk.forward(obs)(0, 0)), 1e-5);
  fs::remove_all(dir);
}

// FFN's update, both thread layouts: no heap allocation after warm-up. (At batch 128 OpenBLAS's
// small-matrix sgemm kernel allocates, for plain MLPs as well: sizes as the other agent tests.)
TEST(FourierCritic, NoAllocationInAnUpdateAfterWarmUp) {
  for (const int threads : {1, 2}) {
    SacConfig config;
    config.hidden = {256, 256};
    config.batch_size = 1024;
    config.num_seed_steps = 0;
    config.replay_capacity = 2000;
    config.critic_features = config.actor_features = nn::FeatureKind::kLff;
    config.fourier_scale = config.actor_fourier_scale = 1e-3;
    SacAgent agent(5, 2, config, 7);
    nn::set_num_threads(threads);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<float> unit(-1, 1);
    float obs[5], next[5], action[2];
    for (int i = 0; i < 1200; ++i) {
      for (float& x : obs) x = unit(rng);
      for (float& x : next) x = unit(rng);
      agent.explore(obs, i, action);
      agent.observe(obs, action, unit(rng), next, false);
    }
    UpdateStats stats;
    for (int step = 0; step < 4; ++step) agent.update(step, &stats);
    const auto updates = support::allocations_during([&] {
      for (int step = 4; step < 8; ++step) agent.update(step, &stats);
    });
    EXPECT_EQ(updates, 0u) << threads << " thread(s)";
    const auto acts = support::allocations_during([&] {
      for (int step = 0; step < 8; ++step) agent.act(obs, false, action);
    });
    EXPECT_EQ(acts, 0u);
    EXPECT_TRUE(std::isfinite(stats.critic_loss));
  }
  nn::set_num_threads(1);
}

}  // namespace
}  // namespace ntk_sac::sac
