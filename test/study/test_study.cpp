// Study files: expansion into paired runs, errors named with their line, the study directory's
// claim; the statistics of curves: the bootstrap interval against a known distribution, AUC and
// steps to threshold on hand-made curves; an eval.csv that is a FIFO is refused.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "common/errors.h"
#include "ntk_sac/sac/settings.h"
#include "ntk_sac/study/statistics.h"
#include "ntk_sac/study/study.h"
#include "ntk_sac/support/files.h"

namespace ntk_sac::study {
namespace {
namespace fs = std::filesystem;

const char* kStudy = R"(name: small
tasks: [cartpole_swingup, cartpole_balance]
seeds: [1, 2, 3]
steps: 5000
settings:
  hidden: [64, 64]
  batch_size: 64
  eval_every: 1000
baseline: relu
thresholds: {cartpole_balance: 800}
conditions:
  relu: {}
  relu_pretrained:
    pretrain: {episodes: 10, epochs: 20, lr: 1.0e-8}
  tanh:
    activation: tanh
)";

TEST(Study, ExpandsIntoPairedRunsOfEveryTaskConditionAndSeed) {
  const StudyFile s = parse_study(kStudy);
  const auto runs = expand(s, "/d");
  ASSERT_EQ(runs.size(), 2u * 3u * 3u);
  EXPECT_EQ(runs[0].id, "cartpole_swingup/relu/seed1");
  EXPECT_EQ(runs[0].config.out, "/d/cartpole_swingup/relu/seed1/train");
  EXPECT_EQ(runs[1].id, "cartpole_swingup/relu_pretrained/seed1");  // seed by seed
  EXPECT_EQ(runs.back().id, "cartpole_balance/tanh/seed3");
  for (const study::Run& r : runs) {
    EXPECT_EQ(r.config.steps, 5000);
    EXPECT_EQ(r.config.seed, r.seed);
    EXPECT_EQ(r.config.task, r.task);
    EXPECT_EQ(r.config.sac.hidden, (std::vector<int>{64, 64}));
    EXPECT_EQ(r.config.sac.batch_size, 64);
    EXPECT_EQ(r.config.sac.activation == nn::ActivationKind::kTanh, r.condition == "tanh");
    EXPECT_EQ(r.pretraining.enabled, r.condition == "relu_pretrained");
    EXPECT_NO_THROW(r.config.validate());
  }
  // Paired: within a task and seed, conditions differ only in what the condition sets, so the
  // ReLU runs share the seed (networks, episodes) and every other setting.
  auto yaml_of = [](const study::Run& r) {
    sac::TrainConfig c = r.config;
    c.out.clear();
    return sac::to_yaml(c);
  };
  EXPECT_EQ(yaml_of(runs[0]), yaml_of(runs[1]));  // relu and relu_pretrained, seed 1
  EXPECT_NE(yaml_of(runs[0]), yaml_of(runs[3]));  // relu of another seed
  EXPECT_EQ(runs[1].pretraining.episodes, 10);
  EXPECT_EQ(runs[1].pretraining.epochs, 20);
  EXPECT_DOUBLE_EQ(runs[1].pretraining.lr, 1e-8);
  EXPECT_EQ(runs[1].pretraining.a, 0);  // the preset's
  EXPECT_EQ(s.baseline, "relu");
  EXPECT_DOUBLE_EQ(s.thresholds.at("cartpole_balance"), 800);
  // seeds: N means 1..N
  const StudyFile counted =
      parse_study("tasks: [cartpole_swingup]\nseeds: 4\nsteps: 10\nconditions: {a: {}}\n");
  EXPECT_EQ(counted.seeds, (std::vector<std::uint64_t>{1, 2, 3, 4}));
}

void expect_refused(const std::string& text, const std::string& fragment) {
  try {
    parse_study(text, "s.yaml");
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Study, BadFilesAreRefusedNamingTheLine) {
  const std::string head = "tasks: [cartpole_swingup]\nseeds: [1]\nsteps: 100\n";
  expect_refused(head + "conditions:\n  a: {batch_sise: 3}\n", "s.yaml line 5: unknown setting");
  expect_refused(head + "conditions:\n  a: {batch_size: many}\n",
                 "s.yaml line 5: batch_size: 'many' is not an integer");
  expect_refused("tasks: [cartpole_nonesuch]\nseeds: [1]\nsteps: 1\nconditions: {a: {}}\n",
                 "s.yaml line 1: unknown task 'cartpole_nonesuch'");
  expect_refused(head + "conditions:\n  a: {activation: relu}\n  b: {activation: relu}\n",
                 "line 6: condition b differs from condition a only by its name");
  expect_refused(head +
                     "conditions:\n  a: {}\n  b: {pretrain: {episodes: 10}}\n  c: "
                     "{pretrain: {episodes: 10}}\n",
                 "condition c differs from condition b only by its name");
  expect_refused(head + "conditions:\n  a: {seed: 3}\n", "'seed' is decided by the study");
  expect_refused(head + "conditions:\n  a: {pretrain: {epoch: 3}}\n",
                 "pretrain: unknown key 'epoch'");
  // Shapes yaml-cpp cannot take as the reader asks (found by fuzzing; its exception escaped).
  expect_refused("tasks: [cartpole_swingup]\nseeds:\n  a: 2\nsteps: 1\nconditions: {a: {}}\n",
                 "s.yaml line 3: seeds: a positive count or a list of seeds");
  expect_refused("tasks: [cartpole_swingup]\nseeds: [1]\nsteps: 1\n? [x]\n: 1\n", "s.yaml");
  expect_refused(head + "conditions:\n  a: {}\nbaseline: b\n", "baseline 'b' is no condition");
  expect_refused(head + "colors: 3\nconditions:\n  a: {}\n", "s.yaml line 4: unknown key 'colors'");
  expect_refused(head, "no conditions");
  const std::string two = head + "conditions:\n  a: {}\n  b: {activation: tanh}\n";
  expect_refused(two + "pairs: [[b, c]]\n", "s.yaml line 7: pairs: 'c' is no condition");
  expect_refused(two + "pairs: [[b, b]]\n", "line 7: pairs: each pair is [condition, reference]");
  expect_refused(two + "pairs: [[a, b, a]]\n", "each pair is [condition, reference]");
  expect_refused(two + "pairs: {b: a}\n", "line 7: pairs: a list of [condition, reference]");
  expect_refused(head + "conditions:\n  a: {log_std_min: 5}\n", "log_std_min must be below");
}

TEST(Study, PairsAreReadAndDoNotMakeAnotherStudy) {
  const std::string text =
      "tasks: [cartpole_swingup]\nseeds: [1]\nsteps: 100\nconditions:\n"
      "  a: {}\n  b: {activation: tanh}\n  c: {hidden: [8]}\n";
  const StudyFile s = parse_study(text + "pairs: [[b, a], [c, b]]\n");
  ASSERT_EQ(s.pairs.size(), 2u);
  EXPECT_EQ(s.pairs[1], std::make_pair(std::string("c"), std::string("b")));
  // Reporting only: the same runs, so a directory of the study without pairs takes it.
  const fs::path dir = fs::temp_directory_path() / ("ntk_sac_pairs_" + std::to_string(getpid()));
  fs::remove_all(dir);
  claim_directory(parse_study(text), dir.string());
  EXPECT_NO_THROW(claim_directory(s, dir.string()));
  fs::remove_all(dir);
}

TEST(Study, ADirectoryBelongsToOneStudy) {
  const fs::path dir = fs::temp_directory_path() / ("ntk_sac_study_" + std::to_string(getpid()));
  fs::remove_all(dir);
  const StudyFile s = parse_study(kStudy);
  claim_directory(s, dir.string());
  EXPECT_TRUE(fs::exists(dir / "study.yaml"));
  // The same study (comments and order of keys aside) may continue there.
  claim_directory(parse_study(std::string("# resumed\n") + kStudy), dir.string());
  std::string other = kStudy;
  other.replace(other.find("steps: 5000"), 11, "steps: 6000");
  try {
    claim_directory(parse_study(other), dir.string());
    ADD_FAILURE() << "another study claimed the directory";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("holds runs of another study"), std::string::npos);
  }
  fs::remove_all(dir);
}

TEST(Statistics, BootstrapIntervalCoversTheMeanAtItsLevel) {
  // Samples of 30 from N(2, 1): the 95% interval should cover 2 about 95% of the time and be
  // about 2 * 1.96 / sqrt(30) wide.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(2.0, 1.0);
  int covered = 0;
  double width = 0;
  const int trials = 400;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> v(30);
    for (double& x : v) x = normal(rng);
    const Interval i = bootstrap_mean(v, 0.95, 2000, std::uint64_t(t));
    covered += i.low <= 2.0 && 2.0 <= i.high;
    width += (i.high - i.low) / trials;
    EXPECT_LE(i.low, i.estimate);
    EXPECT_GE(i.high, i.estimate);
  }
  EXPECT_NEAR(double(covered) / trials, 0.95, 0.04);  // the percentile bootstrap runs a bit low
  EXPECT_NEAR(width, 2 * 1.96 / std::sqrt(30.0), 0.06);
  const Interval one = bootstrap_mean({5.0});
  EXPECT_EQ(one.low, 5.0);
  EXPECT_EQ(one.high, 5.0);
  EXPECT_THROW(bootstrap_mean({}), std::invalid_argument);
}

TEST(Statistics, AreaAndStepsToThresholdOfHandMadeCurves) {
  const Curve ramp{{0, 1000, 2000, 4000}, {0, 100, 200, 200}};
  // (0+100)/2*1000 + (100+200)/2*1000 + 200*2000 = 50000 + 150000 + 400000 over 4000 steps.
  EXPECT_DOUBLE_EQ(area_under_curve(ramp), 150.0);
  EXPECT_EQ(steps_to_threshold(ramp, 150), 2000);
  EXPECT_EQ(steps_to_threshold(ramp, 100), 1000);
  EXPECT_FALSE(steps_to_threshold(ramp, 201).has_value());
  EXPECT_DOUBLE_EQ(area_under_curve(Curve{{5000}, {42}}), 42.0);
}

TEST(Statistics, ReadsEvalCsvAndNamesBadRows) {
  const fs::path p = fs::temp_directory_path() / ("ntk_sac_eval_" + std::to_string(getpid()));
  std::ofstream(p) << "step,mean_return,return_1\n1000,10.5,10.5\n2000,20,20\n";
  const Curve c = read_eval_csv(p.string());
  EXPECT_EQ(c.steps, (std::vector<std::int64_t>{1000, 2000}));
  EXPECT_EQ(c.returns, (std::vector<double>{10.5, 20}));
  std::ofstream(p) << "step,mean_return\n1000,x\n";
  try {
    read_eval_csv(p.string());
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
  fs::remove(p);
  ASSERT_EQ(::mkfifo(p.c_str(), 0600), 0);  // refused at once, never waited on
  EXPECT_CONTAINS(test::error_of<support::FileError>([&] { read_eval_csv(p.string()); }),
                  "not a regular file (a FIFO)");
  fs::remove(p);
}

}  // namespace
}  // namespace ntk_sac::study
