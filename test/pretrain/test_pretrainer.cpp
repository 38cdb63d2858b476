// Pairs from transitions, presets, critic files, and whole pretraining runs on small critics.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "ntk_sac/pretrain/objective.h"
#include "ntk_sac/pretrain/pretrainer.h"
#include "toy_experience.h"

namespace ntk_sac::pretrain {
namespace {

namespace fs = std::filesystem;

Transition make(std::uint32_t source, std::uint32_t ep, std::uint32_t step, float value,
                bool terminal = false) {
  Transition t;
  t.task = "toy";
  t.source = source;
  t.episode = ep;
  t.step = step;
  t.observation = {value, -value};
  t.action = {value / 10};
  t.next_observation = {value + 1, -value - 1};
  t.terminal = terminal;
  return t;
}

using Pair = std::pair<std::int64_t, std::int64_t>;

TEST(Experience, PairsTheNextStepOfTheSameEpisodeAndSource) {
  // Two sources reuse episode 0; messages interleave; episode 1 ends in a terminal state.
  std::vector<Transition> ts = {make(0, 0, 0, 0),       make(1, 0, 0, 10), make(0, 0, 1, 1),
                                make(1, 0, 1, 11),      make(0, 0, 2, 2),  make(0, 1, 0, 20),
                                make(0, 1, 1, 21, true)};
  std::int64_t mismatched = -1;
  const Experience e = make_experience(ts, &mismatched);
  EXPECT_EQ(e.obs_dim, 2);
  EXPECT_EQ(e.action_dim, 1);
  EXPECT_EQ(e.num_transitions(), 7);
  // (0,0,0)->(0,0,1), (1,0,0)->(1,0,1), (0,0,1)->(0,0,2), (0,1,0)->(0,1,1). Last steps and the
  // terminal transition give none.
  ASSERT_EQ(e.num_pairs(), 4);
  EXPECT_EQ(e.pairs[0], Pair(0, 2));
  EXPECT_EQ(e.pairs[1], Pair(1, 3));
  EXPECT_EQ(e.pairs[2], Pair(2, 4));
  EXPECT_EQ(e.pairs[3], Pair(5, 6));
  EXPECT_EQ(mismatched, 0);
  // a' is the action of the successor.
  EXPECT_FLOAT_EQ(e.state_action(e.pairs[1].second, 2), 1.1f);
  ts[2].observation[0] = 99;  // s' of step 0 no longer matches step 1's s
  make_experience(ts, &mismatched);
  EXPECT_EQ(mismatched, 1);
  ts[3].action.push_back(0);
  EXPECT_THROW(make_experience(ts), std::invalid_argument);
}

TEST(Experience, ProbeIndices) {
  std::vector<Transition> ts;
  for (std::uint32_t i = 0; i < 50; ++i) ts.push_back(make(0, 0, i, float(i)));
  const auto e = make_experience(ts);
  const auto first = probe_indices(e, 8, -1);
  ASSERT_EQ(first.size(), 8u);
  EXPECT_EQ(first[7], 7);
  const auto s1 = probe_indices(e, 8, 3), s2 = probe_indices(e, 8, 3);
  EXPECT_EQ(s1, s2);
  EXPECT_NE(s1, first);
  EXPECT_EQ(probe_indices(e, 500, -1).size(), 50u);
}

TEST(Experience, UniqueStepsDropsRepeatsAndCountsGaps) {
  // Episode 0: steps 0-9 with 3 and 5-6 lost and step 2 received twice; source 1 reuses episode
  // 0 (not a repeat); episode 2 starts at step 1 (step 0 lost).
  std::vector<Transition> ts;
  for (std::uint32_t k = 0; k < 10; ++k) {
    if (k == 3 || k == 5 || k == 6) continue;
    ts.push_back(make(0, 0, k, float(k)));
    if (k == 2) ts.push_back(make(0, 0, k, 99.0f));
  }
  ts.push_back(make(1, 0, 0, 50));
  ts.push_back(make(1, 0, 1, 51));
  ts.push_back(make(0, 2, 1, 71));
  ts.push_back(make(0, 2, 2, 72));
  StepAudit audit;
  const std::vector<Transition> unique = unique_steps(ts, &audit);
  EXPECT_EQ(audit.episodes, 3);
  EXPECT_EQ(audit.duplicates, 1);
  EXPECT_EQ(audit.missing, 4);
  EXPECT_EQ(audit.first_gap, "episode 0 step 3");
  ASSERT_EQ(unique.size(), ts.size() - 1);
  EXPECT_FLOAT_EQ(unique[2].observation[0], 2.0f);  // the first copy is kept
  // Pairs only across consecutive steps: episode 0 (0,1), (1,2), (7,8), (8,9); source 1's
  // (0,1); episode 2's (1,2).
  EXPECT_EQ(make_experience(unique).num_pairs(), 6);
  // Without repeats the whole stream is kept, in order.
  StepAudit clean;
  EXPECT_EQ(unique_steps(unique, &clean).size(), unique.size());
  EXPECT_EQ(clean.duplicates, 0);
}

TEST(Experience, ProbeDescription) {
  std::vector<Transition> ts;
  for (std::uint32_t i = 0; i < 50; ++i) ts.push_back(make(0, 0, i, float(i)));
  const auto e = make_experience(ts);
  EXPECT_EQ(describe_probe(e, 8, 0), "random 8 of 50 transitions (seed 0)");
  EXPECT_EQ(describe_probe(e, 80, -1), "first 50 of 50 transitions");
  // The default probe is seeded random across the experience, not its first steps.
  const PretrainConfig c;
  EXPECT_GE(c.probe_seed, 0);
  EXPECT_NE(probe_indices(e, 8, c.probe_seed), probe_indices(e, 8, -1));
}

TEST(Presets, TableA1FromTheRepositoryConfig) {
  PretrainConfig c;
  ASSERT_TRUE(apply_task_preset("quadruped_run", c)) << config_directory();
  EXPECT_DOUBLE_EQ(c.mu, 1e-4);
  EXPECT_DOUBLE_EQ(c.a, 1);
  EXPECT_DOUBLE_EQ(c.b, 10);
  EXPECT_DOUBLE_EQ(c.lr, 1e-6);
  EXPECT_EQ(c.epochs, 100);
  EXPECT_EQ(c.batch, 1024);
  PretrainConfig h;
  ASSERT_TRUE(apply_task_preset("hopper_hop", h));
  EXPECT_DOUBLE_EQ(h.mu, 1e-6);
  PretrainConfig w;
  ASSERT_TRUE(apply_task_preset("walker_run", w));
  EXPECT_DOUBLE_EQ(w.mu, 1e-5);
  EXPECT_DOUBLE_EQ(w.b, 10);
  PretrainConfig none;
  EXPECT_FALSE(apply_task_preset("no_such_task", none));
}

TEST(Presets, UnknownKeyIsAnErrorNamingTheFile) {
  const fs::path dir = fs::temp_directory_path() / "ntk_sac_preset_test";
  fs::create_directories(dir / "tasks");
  std::ofstream(dir / "tasks" / "toy.yaml") << "pretrain:\n  mu: 1e-5\n  lamda: 3\n";
  PretrainConfig c;
  try {
    apply_task_preset("toy", c, dir.string());
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("toy.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("lamda"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(Presets, ExplicitValueOverPresetOverDefault) {
  const fs::path dir = fs::temp_directory_path() / "ntk_sac_precedence_test";
  fs::create_directories(dir / "tasks");
  std::ofstream(dir / "tasks" / "toy.yaml") << "pretrain:\n  a: 3\n  lr: 5e-7\n  epochs: 7\n";
  const PretrainConfig defaults;
  PretrainConfig c;
  c.mu = 0.5;  // a value left from before is not kept: the default is
  ExplicitHyperparameters given;
  given.a = 0.0;  // explicit 0 beats the preset's 3
  given.epochs = 2;
  ASSERT_TRUE(resolve_hyperparameters("toy", given, c, true, dir.string()));
  EXPECT_EQ(c.a, 0.0);
  EXPECT_EQ(c.epochs, 2);
  EXPECT_EQ(c.lr, 5e-7);         // the preset's
  EXPECT_EQ(c.mu, defaults.mu);  // neither given nor in the preset
  EXPECT_EQ(c.b, defaults.b);

  PretrainConfig no_preset;
  EXPECT_FALSE(resolve_hyperparameters("toy", given, no_preset, false, dir.string()));
  EXPECT_EQ(no_preset.lr, defaults.lr);
  EXPECT_EQ(no_preset.a, 0.0);

  PretrainConfig no_file;
  EXPECT_FALSE(resolve_hyperparameters("no_such_task", {}, no_file, true, dir.string()));
  EXPECT_EQ(no_file.a, defaults.a);

  std::ofstream(dir / "tasks" / "bad.yaml") << "pretrain:\n  a: [1, 2]\n";
  PretrainConfig bad;
  EXPECT_THROW(resolve_hyperparameters("bad", {}, bad, true, dir.string()), std::invalid_argument);

  // A task name (from a bag or a request) never becomes a path: ../outside is refused, not read.
  std::ofstream(dir / "outside.yaml") << "pretrain:\n  a: 3\n";
  PretrainConfig escaped;
  try {
    apply_task_preset("../outside", escaped, dir.string());
    ADD_FAILURE() << "a preset outside tasks/ was read";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'../outside' is not a task name"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(escaped.a, defaults.a);
  fs::remove_all(dir);
}

TEST(CriticFile, RoundTripAndErrors) {
  CriticSpec spec;
  spec.obs_dim = 3;
  spec.action_dim = 2;
  spec.hidden = {8, 4};
  spec.activation = nn::ActivationKind::kTanh;
  auto c = make_critic<double>(spec, 4);
  EXPECT_NE(c.q[0].parameters(), c.q[1].parameters());  // own initialisation per head
  c.metadata["pretrain.a"] = "1";
  const std::string path = (fs::temp_directory_path() / "ntk_sac_critic_test.safetensors").string();
  save_critic(path, c);
  const auto back = load_critic<double>(path);
  EXPECT_TRUE(back.spec == spec);
  EXPECT_EQ(back.metadata.at("pretrain.a"), "1");
  EXPECT_EQ(back.q[1].parameters(), c.q[1].parameters());  // float-exact: initialised in float
  EXPECT_EQ(back.metadata.at("format"), "ntk_sac.double_q_critic");
  const auto names = back.q[0].named_parameters("Q1.");
  EXPECT_EQ(names.front().name, "Q1.0.weight");
  EXPECT_EQ(names[2].name, "Q1.2.weight");
  std::ofstream(path, std::ios::binary | std::ios::trunc) << "garbage";
  try {
    load_critic<double>(path);
    FAIL() << "no error";
  } catch (const nn::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  fs::remove(path);
}

using test::toy_experience;

PretrainConfig small_config(const std::string& out) {
  PretrainConfig c;
  c.hidden = {32, 32};
  c.epochs = 4;
  c.batch = 64;
  c.lr = 1e-6;
  c.mu = 1e-4;
  c.probe_n = 16;
  c.seed = 3;
  c.out_path = out;
  return c;
}

// Mean of J_SUR over `draws` fixed U (common random numbers) on every pair: the expectation SGD
// ascends, up to Monte-Carlo noise that is the same before and after.
double mean_surrogate(const std::string& path, const Experience& e, const PretrainConfig& cfg,
                      int draws) {
  auto c = load_critic<double>(path);
  nn::MatrixD x2(2 * e.num_pairs(), e.input_dim());
  for (std::int64_t i = 0; i < e.num_pairs(); ++i) {
    x2.row(i) = e.state_action.row(e.pairs[std::size_t(i)].first).cast<double>();
    x2.row(e.num_pairs() + i) = e.state_action.row(e.pairs[std::size_t(i)].second).cast<double>();
  }
  SurrogateObjective<double> obj(c.q[0]);
  GaussianSource gauss(99);
  nn::VectorD u(Eigen::Index(c.q[0].num_parameters())), g;
  double sum = 0;
  for (int k = 0; k < draws; ++k) {
    gauss.fill(u);
    sum += obj.evaluate(c.q[0], x2, u, {cfg.a, cfg.b, cfg.mu}, g);
  }
  return sum / draws;
}

TEST(Pretrain, AscendsTheSurrogateAndWritesALoadableCheckpoint) {
  const auto e = toy_experience(8, 50, 1);
  const std::string out =
      (fs::temp_directory_path() / "ntk_sac_pretrain_test.safetensors").string();
  for (double b : {1.0, 10.0}) {
    auto cfg = small_config(out);
    cfg.b = b;
    cfg.num_u = 8;
    cfg.epochs = 10;
    int calls = 0;
    double before = 0;
    const auto r = pretrain(e, cfg, [&](const EpochProgress& p) {
      if (p.epoch == 0) before = mean_surrogate(out, e, cfg, 2000);
      EXPECT_EQ(p.epoch, calls++);
      EXPECT_TRUE(std::isfinite(p.heads[0].j));
    });
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(calls, cfg.epochs + 1);
    const std::int64_t steps_per_epoch = (e.num_pairs() + cfg.batch - 1) / cfg.batch;
    EXPECT_EQ(r.steps_per_head, cfg.epochs * steps_per_epoch);
    EXPECT_EQ(r.steps, 2 * r.steps_per_head);  // both heads
    EXPECT_EQ(r.history.back().steps, r.steps_per_head);
    const double after = mean_surrogate(out, e, cfg, 2000);
    EXPECT_GT(after, before) << "b = " << b;
    std::printf(
        "[ measure  ] b %g: mean J_SUR %.4g -> %.4g, NTK diag %.4g -> %.4g, ratio %.3f -> "
        "%.3f\n",
        b, before, after, r.before[0].mean_diagonal, r.after[0].mean_diagonal, r.before[0].ratio,
        r.after[0].ratio);
  }
  auto cfg = small_config(out);
  cfg.num_u = 8;
  const auto r = pretrain(e, cfg);
  // The reported "after" is the saved file's NTK.
  auto c = load_critic<double>(out);
  EXPECT_EQ(c.metadata.at("pretrain.epochs_done"), "4");
  EXPECT_EQ(c.metadata.at("task"), "toy");
  EXPECT_EQ(r.probe, describe_probe(e, 16, cfg.probe_seed));
  const auto probe = gather_rows<double>(e.state_action, probe_indices(e, 16, cfg.probe_seed));
  const auto m = ntk_metrics(ntk(c.q[1], probe));
  EXPECT_DOUBLE_EQ(m.mean_diagonal, r.after[1].mean_diagonal);
  EXPECT_DOUBLE_EQ(m.ratio, r.after[1].ratio);
  // So is the reported kernel (what the heatmaps draw), and "before" is the initial one's.
  const nn::MatrixD k = ntk(c.q[1], probe);
  ASSERT_EQ(r.kernel_after[1].rows(), 16);
  EXPECT_LE((r.kernel_after[1] - k).cwiseAbs().maxCoeff(), 1e-12 * k.cwiseAbs().maxCoeff());
  EXPECT_DOUBLE_EQ(ntk_metrics(r.kernel_before[0]).mean_diagonal, r.before[0].mean_diagonal);
  EXPECT_DOUBLE_EQ(ntk_metrics(r.kernel_after[0]).mean_diagonal, r.after[0].mean_diagonal);
  // Continuing from the file with 0 epochs changes nothing.
  auto again = small_config("");
  again.init_path = out;
  again.epochs = 0;
  const auto r0 = pretrain(e, again);
  EXPECT_DOUBLE_EQ(r0.before[1].mean_diagonal, r.after[1].mean_diagonal);
  fs::remove(out);
}

TEST(Pretrain, SameSeedSameRunAndPrecisions) {
  const auto e = toy_experience(4, 40, 2);
  auto cfg = small_config("");
  cfg.epochs = 2;
  cfg.precision = Precision::kDouble;
  const auto a = pretrain(e, cfg), b = pretrain(e, cfg);
  EXPECT_EQ(a.after[0].mean_diagonal, b.after[0].mean_diagonal);
  cfg.precision = Precision::kFloat;
  const auto f = pretrain(e, cfg);
  EXPECT_NEAR(f.after[0].mean_diagonal, a.after[0].mean_diagonal, 1e-2 * a.after[0].mean_diagonal);
  cfg.num_u = 3;
  cfg.precision = Precision::kDouble;
  const auto k3 = pretrain(e, cfg);
  ASSERT_TRUE(k3.ok());
  EXPECT_NE(k3.after[0].mean_diagonal, a.after[0].mean_diagonal);
}

TEST(Pretrain, ExactObjectiveRuns) {
  const auto e = toy_experience(2, 30, 5);
  auto cfg = small_config("");
  cfg.hidden = {8, 8};
  cfg.epochs = 2;
  cfg.batch = 16;
  cfg.lr = 1e-2;
  cfg.objective = Objective::kExact;
  const auto r = pretrain(e, cfg);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_GT(r.after[0].mean_diagonal, r.before[0].mean_diagonal);
}

TEST(Pretrain, DivergenceStopsAndKeepsTheLastFiniteEpoch) {
  const auto e = toy_experience(4, 40, 3);
  const std::string out = (fs::temp_directory_path() / "ntk_sac_diverge_test.safetensors").string();
  auto cfg = small_config(out);
  cfg.lr = 1e30;
  cfg.epochs = 50;
  const auto r = pretrain(e, cfg);
  EXPECT_EQ(r.status, PretrainResult::Status::kDiverged);
  EXPECT_NE(r.message.find("diverged"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find(out), std::string::npos) << r.message;
  auto c = load_critic<double>(out);
  EXPECT_TRUE(c.q[0].parameters().allFinite());
  EXPECT_TRUE(c.q[1].parameters().allFinite());
  EXPECT_LT(std::stoi(c.metadata.at("pretrain.epochs_done")), 50);
  fs::remove(out);
}

// A step size that blows the network up without overflowing (its kernel 10^30 times larger, its
// ReLU units dead) is stopped as diverged, not returned as a pretrained critic.
TEST(Pretrain, ExplodingKernelIsDiverged) {
  const auto e = toy_experience(4, 40, 3);
  int exploded = 0;
  for (const double lr : {1e-3, 1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3}) {
    auto cfg = small_config("");
    cfg.lr = lr;
    cfg.epochs = 10;
    cfg.precision = Precision::kFloat;
    const auto r = pretrain(e, cfg);
    if (r.ok()) {
      for (int h = 0; h < 2; ++h)
        EXPECT_LE(r.after[h].mean_diagonal, 1e6 * r.before[h].mean_diagonal) << "lr " << lr;
    } else {
      EXPECT_EQ(r.status, PretrainResult::Status::kDiverged) << r.message;
      exploded += r.message.find("grew") != std::string::npos;
    }
  }
  EXPECT_GT(exploded, 0) << "no step size exploded the kernel without overflowing";
}

TEST(Pretrain, CancelAndBadInput) {
  const auto e = toy_experience(4, 40, 3);
  auto cfg = small_config("");
  std::atomic<bool> cancel{true};
  EXPECT_EQ(pretrain(e, cfg, {}, &cancel).status, PretrainResult::Status::kCancelled);
  auto bad = cfg;
  bad.batch = 0;
  EXPECT_THROW(pretrain(e, bad), std::invalid_argument);
  bad = cfg;
  bad.mu = -1;
  EXPECT_THROW(pretrain(e, bad), std::invalid_argument);
  bad = cfg;
  bad.task = "cartpole_swingup";
  EXPECT_THROW(pretrain(e, bad), std::invalid_argument);
  bad = cfg;
  bad.out_path = "/nonexistent/dir/c.safetensors";
  EXPECT_THROW(pretrain(e, bad), nn::CheckpointError);
  EXPECT_THROW(pretrain(Experience{}, cfg), std::invalid_argument);
  // An init critic of other dimensions.
  CriticSpec other;
  other.obs_dim = 7;
  other.action_dim = 1;
  other.hidden = {4};
  const std::string path = (fs::temp_directory_path() / "ntk_sac_other.safetensors").string();
  save_critic(path, make_critic<double>(other, 0));
  bad = cfg;
  bad.init_path = path;
  EXPECT_THROW(pretrain(e, bad), std::invalid_argument);
  fs::remove(path);
}

}  // namespace
}  // namespace ntk_sac::pretrain
