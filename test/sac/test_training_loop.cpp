// The training loop end to end on a tiny configuration: a run interrupted anywhere (mid training
// episode, mid evaluation, between episodes) and resumed is the same run, bit for bit; the
// evaluation schedule is the documented one; bad input is refused before any work; a pretrained
// critic initialises both critics and the target.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/run_files.h"
#include "common/scratch_dir.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/settings.h"
#include "ntk_sac/sac/training_loop.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::sac {
namespace {
namespace fs = std::filesystem;

using test::fresh_dir;

// cartpole_balance has 1000-step episodes: 2200 steps are two whole training episodes and one cut
// at 2200, with an evaluation after each.
TrainConfig tiny(const fs::path& out) {
  TrainConfig c;
  c.task = "cartpole_balance";
  c.steps = 2200;
  c.seed = 3;
  c.out = out.string();
  c.eval_every = 1000;
  c.eval_episodes = 2;
  c.checkpoint_every = 10000;
  c.log_every = 100;
  c.threads = 1;
  c.sac.hidden = {16, 16};
  c.sac.batch_size = 16;
  c.sac.replay_capacity = 5000;
  c.sac.num_seed_steps = 200;
  return c;
}

// episodes.csv without its wall-clock column.
// One session of a run: until done (true) or until `stop` says so after a step (false).
bool session(const TrainConfig& c, const std::function<bool(TrainingLoop&)>& stop = {}) {
  auto task = tasks::make_task(c.task);
  TrainingLoop loop(c, shape_of(*task, c.task, 1));
  return run_in_process(loop, *task, [&] { return stop && stop(loop); });
}

TEST(TrainingLoop, EvaluatesAfterTheEpisodeThatReachesEachMultipleAndAtTheEnd) {
  const fs::path dir = fresh_dir("schedule");
  ASSERT_TRUE(session(tiny(dir)));
  EXPECT_EQ(test::read_file(dir / "eval.csv").substr(0, 36),
            "step,mean_return,return_1,return_2\n1");
  std::istringstream eval(test::read_file(dir / "eval.csv"));
  std::string line;
  std::vector<long> steps;
  std::getline(eval, line);
  while (std::getline(eval, line)) steps.push_back(std::stol(line));
  EXPECT_EQ(steps, (std::vector<long>{1000, 2000, 2200}));
  // Episodes: train, eval, eval, train, eval, eval, train (cut at 2200), eval, eval.
  std::istringstream episodes(test::read_file(dir / "episodes.csv"));
  std::getline(episodes, line);
  std::string kinds;
  std::vector<long> lengths;
  while (std::getline(episodes, line)) {
    std::vector<std::string> f;
    std::stringstream row(line);
    for (std::string x; std::getline(row, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 6u) << line;
    kinds += f[4] == "1" ? 'e' : 't';
    lengths.push_back(std::stol(f[3]));
  }
  EXPECT_EQ(kinds, "teeteetee");
  EXPECT_EQ(lengths, (std::vector<long>{1000, 1000, 1000, 1000, 1000, 1000, 200, 1000, 1000}));
  // Every episode of the run, training or evaluation, is the next of the seeded sequence: two
  // evaluation episodes from different initial states give different returns.
  std::istringstream e2(test::read_file(dir / "eval.csv"));
  std::getline(e2, line);
  std::getline(e2, line);
  std::vector<std::string> f;
  std::stringstream row(line);
  for (std::string x; std::getline(row, x, ',');) f.push_back(x);
  EXPECT_NE(f[2], f[3]);
  fs::remove_all(dir);
}

TEST(TrainingLoop, InterruptedAnywhereAndResumedIsTheSameRunBitForBit) {
  const fs::path a = fresh_dir("straight"), b = fresh_dir("resumed");
  ASSERT_TRUE(session(tiny(a)));
  // Session 1: mid training episode, mid train.csv interval.
  int calls = 0;
  EXPECT_FALSE(session(tiny(b), [&](TrainingLoop&) { return ++calls == 433; }));
  // Session 2: replays the interrupted episode, then stops in the middle of the first evaluation.
  int in_eval = -1;
  EXPECT_FALSE(session(tiny(b), [&](TrainingLoop& loop) {
    if (in_eval < 0 && loop.step() == 1000 && !loop.replaying()) in_eval = 0;
    return in_eval >= 0 && ++in_eval == 1300;
  }));
  // Session 3: stops between two episodes (right after the second evaluation episode ended).
  bool ended = false;
  EXPECT_FALSE(session(tiny(b), [&](TrainingLoop& loop) {
    if (!loop.on_episode) loop.on_episode = [&](const EpisodeRecord& r) { ended = r.eval; };
    return ended;
  }));
  {
    auto task = tasks::make_task("cartpole_balance");
    TrainingLoop loop(tiny(b), shape_of(*task, "cartpole_balance", 1));
    EXPECT_TRUE(loop.resumed());
    EXPECT_EQ(loop.step(), 1000);
    // The evaluation finished in an earlier session is the loop's last one (progress, summary).
    ASSERT_TRUE(loop.last_eval());
    EXPECT_EQ(loop.last_eval()->step, 1000);
    ASSERT_EQ(loop.last_eval()->returns.size(), 2u);
    std::istringstream eval(test::read_file(a / "eval.csv"));
    std::string header, first;
    std::getline(eval, header);
    std::getline(eval, first);
    EXPECT_NEAR(loop.last_eval()->mean(), std::stod(first.substr(first.find(',') + 1)), 1e-4);
    EXPECT_TRUE(run_in_process(loop, *task));
  }
  const auto sa = nn::load_safetensors((a / "checkpoint.safetensors").string());
  const auto sb = nn::load_safetensors((b / "checkpoint.safetensors").string());
  int compared = 0;
  for (const auto& [name, tensor] : sa.tensors()) {
    ASSERT_TRUE(sb.contains(name)) << name;
    EXPECT_EQ(tensor.bytes, sb.tensors().at(name).bytes) << name;
    ++compared;
  }
  EXPECT_GT(compared, 20);
  for (const char* key : {"rng.policy", "rng.replay", "loop.step", "loop.updates", "loop.episode"})
    EXPECT_EQ(sa.meta(key), sb.meta(key)) << key;
  test::expect_same_logs(a, b);
  EXPECT_EQ(test::read_file(a / "critic_init.safetensors"),
            test::read_file(b / "critic_init.safetensors"));
  // The exported critic is a critic file another run can start from.
  const DoubleQCritic critic = load_critic((a / "critic.safetensors").string());
  EXPECT_EQ(critic.spec().hidden, (std::vector<int>{16, 16}));
  EXPECT_EQ(critic.spec().obs_dim, 5);
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(TrainingLoop, AFinishedRunGoesOnWithALongerBudget) {
  const fs::path a = fresh_dir("budget_straight"), b = fresh_dir("budget_longer");
  TrainConfig longer = tiny(a);
  longer.steps = 3000;
  longer.eval_episodes = 0;
  ASSERT_TRUE(session(longer));
  TrainConfig shorter = tiny(b);
  shorter.steps = 2000;
  shorter.eval_episodes = 0;
  ASSERT_TRUE(session(shorter));
  shorter.steps = 3000;
  ASSERT_TRUE(session(shorter));
  EXPECT_EQ(test::read_file(a / "train.csv"), test::read_file(b / "train.csv"));
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(TrainingLoop, RefusesBadInputBeforeAnyWork) {
  const fs::path dir = fresh_dir("bad");
  const auto task = tasks::make_task("cartpole_balance");
  auto expect_error = [&](TrainConfig c, const std::string& fragment, int action_repeat = 1) {
    try {
      TrainingLoop loop(c, shape_of(*task, "cartpole_balance", action_repeat));
      ADD_FAILURE() << "accepted; expected an error mentioning '" << fragment << "'";
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  TrainConfig c = tiny(dir);
  c.task = "cartpole_swingup";
  expect_error(c, "the settings name cartpole_swingup but the environment is cartpole_balance");
  expect_error(tiny(dir), "action_repeat: the settings give 1", 2);
  c = tiny(dir);
  c.steps = 0;
  expect_error(c, "steps: must be positive (got 0)");
  c = tiny(dir);
  c.sac.batch_size = -1;
  expect_error(c, "batch_size: must be positive (got -1)");
  c = tiny(dir);
  c.sac.discount = 1.5;
  expect_error(c, "discount: must be in [0, 1] (got 1.5)");
  c = tiny(dir);
  c.out = "/proc/ntk_sac_cannot_create";
  expect_error(c, "out: cannot create directory");

  // Critic files of another architecture or task dimensions.
  fs::create_directories(dir);
  CriticSpec wrong;
  wrong.obs_dim = 5;
  wrong.action_dim = 1;
  wrong.hidden = {8};
  const std::string narrow = (dir / "narrow.safetensors").string();
  save_critic(narrow, DoubleQCritic(wrong));
  c = tiny(dir / "run");
  c.critic_init = narrow;
  expect_error(c,
               "narrow.safetensors: critic is obs 5, action 1, hidden 8, relu; this run needs "
               "obs 5, action 1, hidden 16,16, relu");
  wrong.hidden = {16, 16};
  wrong.obs_dim = 6;
  const std::string other_task = (dir / "other_task.safetensors").string();
  save_critic(other_task, DoubleQCritic(wrong));
  c.critic_init = other_task;
  expect_error(c, "obs 6");
  c.critic_init = (dir / "missing.safetensors").string();
  expect_error(c, "no file");
  EXPECT_FALSE(fs::exists(dir / "run"));  // nothing was started, not even the directory
  fs::remove_all(dir);
}

TEST(TrainingLoop, CriticInitSetsBothCriticsAndTheTarget) {
  const fs::path dir = fresh_dir("init");
  fs::create_directories(dir);
  CriticSpec spec;
  spec.obs_dim = 5;
  spec.action_dim = 1;
  spec.hidden = {16, 16};
  DoubleQCritic pretrained(spec);
  std::mt19937_64 rng(99);
  pretrained.initialize(rng);
  const std::string path = (dir / "pretrained.safetensors").string();
  save_critic(path, pretrained, {{"task", "cartpole_balance"}});
  const auto task = tasks::make_task("cartpole_balance");
  const nn::VectorF expected = pretrained.parameters();
  {
    TrainConfig c = tiny(dir / "run");
    c.critic_init = path;
    TrainingLoop loop(c, shape_of(*task, "cartpole_balance", 1));
    EXPECT_EQ(nn::VectorF(loop.agent().critic().parameters()), expected);
    EXPECT_EQ(nn::VectorF(loop.agent().critic_target().parameters()), expected);
    EXPECT_EQ(
        nn::VectorF(load_critic((dir / "run" / "critic_init.safetensors").string()).parameters()),
        expected);
  }
  {
    // The same through set_initial_critic (agent_node's ~load_critic), recorded in config.yaml.
    TrainingLoop loop(tiny(dir / "run2"), shape_of(*task, "cartpole_balance", 1));
    loop.set_initial_critic(path);
    EXPECT_EQ(nn::VectorF(loop.agent().critic_target().parameters()), expected);
    EXPECT_EQ(
        nn::VectorF(load_critic((dir / "run2" / "critic_init.safetensors").string()).parameters()),
        expected);
    EXPECT_EQ(TrainingLoop::saved_config((dir / "run2").string())->critic_init, path);
  }
  fs::remove_all(dir);
}

TEST(TrainingLoop, RefusesToResumeWithOtherSettings) {
  const fs::path dir = fresh_dir("settings");
  TrainConfig c = tiny(dir);
  c.steps = 50;
  c.eval_episodes = 0;
  ASSERT_TRUE(session(c));
  c.steps = 60;  // may change
  c.threads = 2;
  const auto task = tasks::make_task("cartpole_balance");
  EXPECT_TRUE(TrainingLoop(c, shape_of(*task, "cartpole_balance", 1)).resumed());
  c.sac.batch_size = 32;
  try {
    TrainingLoop loop(c, shape_of(*task, "cartpole_balance", 1));
    ADD_FAILURE() << "resumed with another batch size";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("batch_size: saved 16, given 32"), std::string::npos)
        << e.what();
  }
  fs::remove_all(dir);
}

TEST(TrainingLoop, DamagedRunDirectoryIsNamed) {
  const fs::path dir = fresh_dir("damaged");
  TrainConfig c = tiny(dir);
  c.steps = 300;
  ASSERT_TRUE(session(c));
  fs::remove(dir / "eval.csv");
  c.steps = 400;
  const auto task = tasks::make_task("cartpole_balance");
  try {
    TrainingLoop loop(c, shape_of(*task, "cartpole_balance", 1));
    ADD_FAILURE() << "resumed without eval.csv";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("eval.csv is missing"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// The error of resuming `c`, or "" when it resumes.
std::string resume_error(const TrainConfig& c) {
  const auto task = tasks::make_task(c.task);
  try {
    TrainingLoop loop(c, shape_of(*task, c.task, 1));
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(TrainingLoop, ACutOrEditedRowStopsTheResume) {
  const fs::path dir = fresh_dir("rows");
  TrainConfig c = tiny(dir);
  c.steps = 300;
  ASSERT_TRUE(session(c));
  const std::string train =
      test::read_file(dir / "train.csv");  // the header and rows at 100, 200, 300
  c.steps = 400;
  auto with_train_csv = [&](const std::string& text) {
    std::ofstream(dir / "train.csv", std::ios::trunc) << text;
    return resume_error(c);
  };
  std::string error = with_train_csv(train.substr(0, train.size() - 4));  // cut while written
  EXPECT_NE(error.find("train.csv row 3"), std::string::npos) << error;
  EXPECT_NE(error.find("cut short"), std::string::npos) << error;
  const auto row2 = train.find("\n200,");
  ASSERT_NE(row2, std::string::npos);
  error = with_train_csv(train.substr(0, row2 + 5) + "x" + train.substr(row2 + 5));
  EXPECT_NE(error.find("train.csv row 2"), std::string::npos) << error;
  EXPECT_NE(error.find("is not numbers"), std::string::npos) << error;
  error = with_train_csv(train.substr(0, row2 + 1) + "9" + train.substr(row2 + 1));
  EXPECT_NE(error.find("at step 9200, after the checkpoint's 300"), std::string::npos) << error;
  EXPECT_EQ(with_train_csv(train), "");
  fs::remove_all(dir);
}

TEST(TrainingLoop, CheckpointMetadataOutOfRangeIsRefused) {
  const fs::path dir = fresh_dir("metadata");
  TrainConfig c = tiny(dir);
  c.steps = 300;
  ASSERT_TRUE(session(c));
  const std::string path = (dir / "checkpoint.safetensors").string();
  const nn::SafeTensors good = nn::load_safetensors(path);
  c.steps = 400;
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
           {"loop.step", "99999999999"},
           {"loop.episode", "-1"},
           {"loop.rows_episodes", "7"},
           {"loop.wall_s", "nan"},
           {"replay.entries", "-5"},
           {"replay.capacity", "99999999999999999999"},
           {"critic_optimizer.step", "x"},
           {"rng.replay", "garbage"},
       }) {
    nn::SafeTensors bad = good;
    bad.metadata[key] = value;
    nn::save_safetensors(path, bad);
    const std::string error = resume_error(c);
    EXPECT_NE(error.find(key), std::string::npos) << key << " = " << value << ": " << error;
    EXPECT_NE(error.find(path), std::string::npos) << key << " = " << value << ": " << error;
  }
  nn::save_safetensors(path, good);
  EXPECT_EQ(resume_error(c), "");
  fs::remove_all(dir);
}

TEST(TrainingLoop, ResumeRemovesWhatAWriteCutShortLeft) {
  const fs::path dir = fresh_dir("stale");
  TrainConfig c = tiny(dir);
  c.steps = 300;
  ASSERT_TRUE(session(c));
  const pid_t dead = fork();
  if (dead == 0) _exit(0);
  waitpid(dead, nullptr, 0);
  const fs::path stale = dir / ("checkpoint.safetensors.tmp." + std::to_string(dead));
  const fs::path staged = dir / "critic.safetensors.next";
  std::ofstream(stale) << "half a checkpoint";
  std::ofstream(staged) << "a checkpoint never completed";
  c.steps = 400;
  std::ostringstream progress;
  auto task = tasks::make_task(c.task);
  TrainingLoop loop(c, shape_of(*task, c.task, 1), &progress);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_FALSE(fs::exists(staged));
  EXPECT_NE(progress.str().find("removed " + stale.string()), std::string::npos) << progress.str();
  EXPECT_TRUE(run_in_process(loop, *task));
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  fs::remove_all(dir);
}

// Free bytes of the file system holding `dir`.
std::int64_t free_bytes(const fs::path& dir) { return std::int64_t(fs::space(dir).available); }

// A checkpoint that does not fit on the disk leaves no checkpoint without its critic and actor:
// all three are written before any is renamed into place. On a small tmpfs (root only).
TEST(TrainingLoop, ACheckpointThatDoesNotFitLeavesNoneWithoutItsCritic) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to mount a small tmpfs";
  const fs::path dir = fresh_dir("full_disk");
  fs::create_directories(dir);
  if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=16m") != 0) {
    fs::remove_all(dir);
    GTEST_SKIP() << "cannot mount a tmpfs on " << dir << ": " << std::strerror(errno);
  }
  // Sizes of the first checkpoint (at step 250) and its critic, from the same run elsewhere.
  const fs::path reference = fresh_dir("full_disk_reference");
  TrainConfig c = tiny(reference);
  c.sac.hidden = {64, 64};
  EXPECT_FALSE(session(c, [](TrainingLoop& loop) { return loop.step() == 250; }));
  const auto checkpoint_size = std::int64_t(fs::file_size(reference / "checkpoint.safetensors"));
  const auto critic_size = std::int64_t(fs::file_size(reference / "critic.safetensors"));
  fs::remove_all(reference);
  // Room for the checkpoint and half its critic when the save begins.
  c.out = (dir / "run").string();
  std::string error;
  try {
    session(c, [&](TrainingLoop& loop) {
      if (loop.step() < 250) return false;
      const std::int64_t fill = free_bytes(dir) - checkpoint_size - critic_size / 2;
      std::ofstream(dir / "filler")
          << std::string(std::size_t(std::max<std::int64_t>(0, fill)), 'x');
      return true;
    });
  } catch (const std::exception& e) {
    error = e.what();
  }
  EXPECT_NE(error.find("checkpoint.safetensors"), std::string::npos) << error;
  const fs::path run = dir / "run";
  EXPECT_FALSE(fs::exists(run / "checkpoint.safetensors"));
  EXPECT_FALSE(fs::exists(run / "critic.safetensors"));
  for (const auto& e : fs::directory_iterator(run))
    EXPECT_EQ(e.path().filename().string().find(".next"), std::string::npos) << e.path();
  ::umount(dir.c_str());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ntk_sac::sac
