// The training loop's NTK monitor (sac/ntk_monitor.h): its rows are what `ntk_sac ntk` computes on
// the same critic file and probe, its TD interference is the formula on naive per-sample gradients,
// it draws a seeded probe of distinct transitions, and it changes nothing else in the run; in a
// pixel run, its rows are the convolutional critic's NTK (pixel_ntk.h) and TD interference on the
// critic and target of the checkpoint.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "../sac/tiny_pixel_run.h"
#include "common/run_files.h"
#include "common/scratch_dir.h"
#include "ntk_sac/pretrain/critic_io.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/pretrain/pixel_critic.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/ntk_monitor.h"
#include "ntk_sac/sac/pixel_agent.h"
#include "ntk_sac/sac/settings.h"
#include "ntk_sac/sac/training_loop.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::sac {
namespace {
namespace fs = std::filesystem;

using test::fresh_dir;

TrainConfig tiny(const fs::path& out, std::int64_t ntk_every) {
  TrainConfig c;
  c.task = "cartpole_balance";
  c.steps = 1500;
  c.seed = 5;
  c.out = out.string();
  c.eval_every = 1000;
  c.eval_episodes = 1;
  c.log_every = 100;
  c.threads = 1;
  c.ntk_every = ntk_every;
  c.ntk_probe = 24;
  c.sac.hidden = {16, 16};
  c.sac.batch_size = 16;
  c.sac.replay_capacity = 5000;
  c.sac.num_seed_steps = 200;
  return c;
}

void run(const TrainConfig& c) {
  auto task = tasks::make_task(c.task);
  TrainingLoop loop(c, shape_of(*task, c.task, 1));
  ASSERT_TRUE(run_in_process(loop, *task));
}

std::vector<std::vector<double>> rows(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, kNtkHeader);
  std::vector<std::vector<double>> out;
  while (std::getline(in, line)) {
    std::vector<double> r;
    std::istringstream fields(line);
    for (std::string f; std::getline(fields, f, ',');) r.push_back(std::stod(f));
    out.push_back(r);
  }
  return out;
}

TEST(NtkMonitor, RowsAreWhatTheNtkCommandComputesOnTheSavedCriticAndProbe) {
  const fs::path dir = fresh_dir("equal");
  run(tiny(dir, 500));
  const auto r = rows(dir / "ntk.csv");
  // Before the first update (at the seed steps' end), every 500 updates, and the final critic.
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[0][0], 200);
  EXPECT_EQ(r[0][1], 0);
  EXPECT_EQ(r[1][1], 500);
  EXPECT_EQ(r[2][1], 1000);
  EXPECT_EQ(r[3][1], 1300);
  // `ntk_sac ntk --critic critic.safetensors --probe ntk_probe.safetensors`, the same path.
  const NtkProbe probe = load_ntk_probe((dir / "ntk_probe.safetensors").string());
  ASSERT_EQ(probe.size(), 24);
  auto critic = pretrain::load_critic<double>((dir / "critic.safetensors").string());
  const pretrain::NtkMetrics m =
      pretrain::ntk_metrics(pretrain::ntk(critic.q[0], probe.state_action()));
  const auto& last = r.back();
  EXPECT_NEAR(last[2], m.mean_diagonal, 1e-7 * m.mean_diagonal);
  EXPECT_NEAR(last[3], m.mean_abs_off_diagonal, 1e-7 * m.mean_abs_off_diagonal);
  EXPECT_NEAR(last[4], m.ratio, 1e-7);
  EXPECT_EQ(last[6], m.effective_rank);
  // The first row is the critic the run started from.
  auto init = pretrain::load_critic<double>((dir / "critic_init.safetensors").string());
  const auto m0 = pretrain::ntk_metrics(pretrain::ntk(init.q[0], probe.state_action()));
  EXPECT_NEAR(r[0][2], m0.mean_diagonal, 1e-7 * m0.mean_diagonal);
  EXPECT_NEAR(r[0][4], m0.ratio, 1e-7);
  EXPECT_NE(r[0][2], last[2]);  // training moved the kernel
  fs::remove_all(dir);
}

TEST(NtkMonitor, MonitoringChangesNothingElseAndSurvivesResume) {
  const fs::path off = fresh_dir("off"), on = fresh_dir("on"), resumed = fresh_dir("resumed");
  run(tiny(off, 0));
  run(tiny(on, 300));
  EXPECT_FALSE(fs::exists(off / "ntk.csv"));
  test::expect_same_logs(off, on);
  EXPECT_EQ(test::read_file(off / "critic.safetensors"),
            test::read_file(on / "critic.safetensors"));
  {  // interrupted between two rows, then resumed: the same ntk.csv
    auto task = tasks::make_task("cartpole_balance");
    TrainingLoop loop(tiny(resumed, 300), shape_of(*task, "cartpole_balance", 1));
    EXPECT_FALSE(run_in_process(loop, *task, [&] { return loop.updates() == 450; }));
  }
  EXPECT_EQ(rows(resumed / "ntk.csv").size(), 2u);  // updates 0 and 300
  run(tiny(resumed, 300));
  test::expect_same_logs(on, resumed, {"ntk.csv"});
  EXPECT_EQ(test::read_file(on / "ntk_probe.safetensors"),
            test::read_file(resumed / "ntk_probe.safetensors"));
  for (const auto& d : {off, on, resumed}) fs::remove_all(d);
}

TEST(NtkMonitor, ProbeIsSeededAndHoldsDistinctTransitions) {
  ReplayBuffer replay(3, 1, 1000, 100);
  float obs[3], next[3], action[1];
  for (int i = 0; i < 300; ++i) {
    for (int k = 0; k < 3; ++k) obs[k] = float(i) + 0.1f * float(k);
    for (int k = 0; k < 3; ++k) next[k] = obs[k] + 1;
    action[0] = float(i) / 300;
    replay.add(obs, action, float(i), next, i % 100 == 99 ? 0.f : 1.f);
  }
  const NtkProbe a = draw_ntk_probe(replay, 50, 7), b = draw_ntk_probe(replay, 50, 7);
  const NtkProbe c = draw_ntk_probe(replay, 50, 8);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_NE(a.obs, c.obs);
  std::set<float> rewards;
  for (int i = 0; i < a.size(); ++i) {
    rewards.insert(a.reward(i, 0));
    // Each row is one stored transition, its parts together.
    EXPECT_FLOAT_EQ(a.obs(i, 0), a.reward(i, 0));
    EXPECT_FLOAT_EQ(a.action(i, 0), a.reward(i, 0) / 300);
    EXPECT_FLOAT_EQ(a.next_obs(i, 2), a.obs(i, 2) + 1);
  }
  EXPECT_EQ(rewards.size(), 50u);
  EXPECT_EQ(draw_ntk_probe(replay, 1000, 7).size(), 300);  // all of them when there are fewer
}

TEST(NtkMonitor, TdInterferenceIsTheFormulaOnNaivePerSampleGradients) {
  SacConfig config;
  config.hidden = {8, 8};
  config.activation = nn::ActivationKind::kTanh;
  SacAgent agent(4, 2, config, 11, 50);
  std::mt19937_64 g(3);
  std::uniform_real_distribution<float> u(-1, 1);
  NtkProbe p;
  const int n = 10;
  p.obs = nn::MatrixF::NullaryExpr(n, 4, [&] { return u(g); });
  p.action = nn::MatrixF::NullaryExpr(n, 2, [&] { return u(g); });
  p.reward = nn::MatrixF::NullaryExpr(n, 1, [&] { return u(g); });
  p.next_obs = nn::MatrixF::NullaryExpr(n, 4, [&] { return u(g); });
  p.not_done = nn::MatrixF::Ones(n, 1);
  p.not_done(3, 0) = 0;
  // Targets that differ from the critic, as after training.
  agent.critic_target().parameters() *= 0.7f;
  const NtkRecord r = measure_ntk(agent, p);

  // Naive: per-sample gradients of Q1 in double, delta from the float networks sample by sample.
  nn::Network<double> q1 = nn::make_mlp<double>(agent.critic_spec().mlp());
  q1.copy_parameters_from(agent.critic().q1());
  const nn::MatrixD j = pretrain::per_sample_gradients(q1, p.state_action());
  const nn::MatrixD k = j * j.transpose();
  std::vector<double> delta(n);
  for (int i = 0; i < n; ++i) {
    float next_action[2];
    agent.act(p.next_obs.row(i).data(), true, next_action);
    nn::MatrixF next_sa(1, 6), sa(1, 6);
    next_sa << p.next_obs.row(i), next_action[0], next_action[1];
    sa << p.obs.row(i), p.action.row(i);
    const double t1 = agent.critic_target().q1().forward(next_sa)(0, 0);
    const double t2 = agent.critic_target().q2().forward(next_sa)(0, 0);
    delta[std::size_t(i)] = p.reward(i, 0) + config.discount * p.not_done(i, 0) * std::min(t1, t2) -
                            agent.critic().q1().forward(sa)(0, 0);
  }
  double off = 0, diag = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      (a == b ? diag : off) += delta[std::size_t(a)] * delta[std::size_t(b)] * k(a, b);
  const double expected = off / (n * (n - 1));
  EXPECT_NEAR(r.td_interference, expected, 1e-4 * std::abs(expected) + 1e-9);
  EXPECT_NEAR(r.td_interference_ratio, expected / (diag / n), 1e-4);
  EXPECT_NEAR(r.metrics.mean_diagonal, k.diagonal().mean(), 1e-9 * k.diagonal().mean());
}

// A pixel run (tiny_pixel_run.h): each row is Q1's NTK over every parameter, encoder included, and
// its TD interference, recomputed here on the critic and target critic read by name from the run's
// checkpoint.
TEST(NtkMonitor, PixelRowsAreTheConvolutionalCriticsKernelAndTdInterference) {
  const fs::path dir = fresh_dir("pixels");
  TrainConfig c = tiny_pixel_run(dir);
  resolve_action_repeat(c);
  tasks::TaskOptions options;
  options.action_repeat = c.action_repeat;
  auto task = tasks::make_task(c.task, options);
  {
    TrainingLoop loop(c, shape_of(*task, c.task, c.action_repeat, c.pixel.image_size));
    ASSERT_TRUE(run_in_process(loop, *task));
  }
  const auto r = rows(dir / "ntk.csv");
  ASSERT_EQ(r.size(), 4u);  // before the first update, at 100 and 200 updates, the last
  EXPECT_EQ(r[0][1], 0);
  EXPECT_EQ(r[3][1], 299);
  const NtkProbe probe = load_ntk_probe((dir / "ntk_probe.safetensors").string());
  ASSERT_EQ(probe.size(), 12);
  ASSERT_EQ(probe.obs.cols(), 9 * 16 * 16);

  // The checkpoint's critic and target, by their pytorch_sac_ae names, into pixel critics.
  const nn::SafeTensors st = nn::load_safetensors((dir / "checkpoint.safetensors").string());
  PixelSacAgent agent(1, c.pixel_agent(), c.seed);
  agent.load(st);
  const auto init = pretrain::load_pixel_critic<float>((dir / "critic_init.safetensors").string());
  pretrain::PixelCritic<float> critic(init->spec()), target(init->spec());
  for (auto [net, prefix] : {std::pair{&critic, "critic."}, std::pair{&target, "critic_target."}}) {
    st.read_network(net->encoder(), std::string(prefix) + "encoder.");
    st.read_network(net->head(0), std::string(prefix) + "Q1.trunk.");
    st.read_network(net->head(1), std::string(prefix) + "Q2.trunk.");
  }
  const nn::MatrixD k = pretrain::pixel_ntk_naive(critic, 0, probe.obs, probe.action);
  const pretrain::NtkMetrics m = pretrain::ntk_metrics(k);
  const auto& last = r.back();
  EXPECT_NEAR(last[2], m.mean_diagonal, 1e-4 * m.mean_diagonal);
  EXPECT_NEAR(last[3], m.mean_abs_off_diagonal, 1e-4 * m.mean_abs_off_diagonal);
  EXPECT_NEAR(last[4], m.ratio, 1e-4);
  const int n = probe.size();
  std::vector<double> delta(std::size_t(n), 0.0);
  for (int i = 0; i < n; ++i) {
    float next_action[1];
    agent.act(probe.next_obs.row(i).data(), true, next_action);
    target.forward(probe.next_obs.row(i), nn::MatrixF::Constant(1, 1, next_action[0]));
    const double next_q = std::min(target.q(0)(0, 0), target.q(1)(0, 0));
    critic.forward(probe.obs.row(i), probe.action.row(i));
    delta[std::size_t(i)] = probe.reward(i, 0) +
                            c.pixel_agent().discount * probe.not_done(i, 0) * next_q -
                            critic.q(0)(0, 0);
  }
  double off = 0, diag = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      (a == b ? diag : off) += delta[std::size_t(a)] * delta[std::size_t(b)] * k(a, b);
  const double expected = off / (n * (n - 1));
  EXPECT_NEAR(last[7], expected, 1e-3 * std::abs(expected) + 1e-9);
  EXPECT_NEAR(last[8], expected / (diag / n), 1e-3);
  // The first row is the critic the run started from.
  const auto m0 =
      pretrain::ntk_metrics(pretrain::pixel_ntk_naive(*init, 0, probe.obs, probe.action));
  EXPECT_NEAR(r[0][2], m0.mean_diagonal, 1e-4 * m0.mean_diagonal);
  EXPECT_NE(r[0][2], last[2]);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ntk_sac::sac
