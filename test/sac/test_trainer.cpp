// The trainer end to end on a tiny configuration: an interrupted and resumed run is the same run,
// bit for bit; bad input is refused before any work; a pretrained critic initialises both critics
// and the target.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "ntk_sac/sac/trainer.h"

namespace ntk_sac::sac {
namespace {
namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("ntk_sac_test_sac_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

TrainConfig tiny(const fs::path& out) {
  TrainConfig c;
  c.task = "cartpole_balance";
  c.steps = 700;
  c.seed = 3;
  c.out = out.string();
  c.eval_every = 350;
  c.eval_episodes = 1;
  c.checkpoint_every = 10000;
  c.log_every = 100;
  c.threads = 1;
  c.sac.hidden = {16, 16};
  c.sac.batch_size = 16;
  c.sac.replay_capacity = 5000;
  c.sac.num_seed_steps = 200;
  return c;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// train.csv without its wall-clock column.
std::string without_wall_time(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

TEST(Trainer, ResumedRunIsTheSameRunBitForBit) {
  const fs::path a = fresh_dir("straight"), b = fresh_dir("resumed");
  {
    Trainer t(tiny(a));
    EXPECT_FALSE(t.resumed());
    EXPECT_EQ(t.run(), Trainer::Outcome::kCompleted);
  }
  {
    Trainer t(tiny(b));
    EXPECT_EQ(t.run(nullptr, 433), Trainer::Outcome::kInterrupted);  // mid-episode, mid-interval
    EXPECT_EQ(t.step(), 433);
  }
  {
    Trainer t(tiny(b));
    EXPECT_TRUE(t.resumed());
    EXPECT_EQ(t.step(), 433);
    EXPECT_EQ(t.run(), Trainer::Outcome::kCompleted);
  }
  const auto sa = nn::load_safetensors((a / "checkpoint.safetensors").string());
  const auto sb = nn::load_safetensors((b / "checkpoint.safetensors").string());
  int compared = 0;
  for (const auto& [name, tensor] : sa.tensors()) {
    if (name.rfind("trainer.", 0) == 0) continue;
    ASSERT_TRUE(sb.contains(name)) << name;
    EXPECT_EQ(tensor.bytes, sb.tensors().at(name).bytes) << name;
    ++compared;
  }
  EXPECT_GT(compared, 20);
  EXPECT_EQ(sa.meta("rng.policy"), sb.meta("rng.policy"));
  EXPECT_EQ(sa.meta("rng.replay"), sb.meta("rng.replay"));
  const std::string eval_a = read(a / "eval.csv");
  EXPECT_EQ(eval_a, read(b / "eval.csv"));
  EXPECT_EQ(std::count(eval_a.begin(), eval_a.end(), '\n'), 3);  // header, 350, 700
  EXPECT_EQ(without_wall_time(read(a / "train.csv")), without_wall_time(read(b / "train.csv")));
  // The exported critic is a critic file another run can start from.
  const DoubleQCritic critic = load_critic((a / "critic.safetensors").string());
  EXPECT_EQ(critic.spec().hidden, (std::vector<int>{16, 16}));
  EXPECT_EQ(critic.spec().obs_dim, 5);
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(Trainer, RefusesBadInputBeforeAnyWork) {
  const fs::path dir = fresh_dir("bad");
  auto expect_error = [&](TrainConfig c, const std::string& fragment) {
    try {
      Trainer t(c);
      ADD_FAILURE() << "accepted; expected an error mentioning '" << fragment << "'";
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  TrainConfig c = tiny(dir);
  c.task = "cartpole_nonesuch";
  expect_error(c, "unknown task");
  c = tiny(dir);
  c.steps = 0;
  expect_error(c, "steps must be positive");
  c = tiny(dir);
  c.sac.batch_size = -1;
  expect_error(c, "batch must be positive");
  c = tiny(dir);
  c.out = "/proc/ntk_sac_cannot_create";
  expect_error(c, "cannot create output directory");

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

TEST(Trainer, CriticInitSetsBothCriticsAndTheTarget) {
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
  TrainConfig c = tiny(dir / "run");
  c.critic_init = path;
  Trainer t(c);
  const nn::VectorF expected = pretrained.parameters();
  EXPECT_EQ(nn::VectorF(t.agent().critic().parameters()), expected);
  EXPECT_EQ(nn::VectorF(t.agent().critic_target().parameters()), expected);
  fs::remove_all(dir);
}

TEST(Trainer, RefusesToResumeWithOtherSettings) {
  const fs::path dir = fresh_dir("settings");
  {
    TrainConfig c = tiny(dir);
    c.steps = 50;
    c.eval_episodes = 0;
    Trainer(c).run();
  }
  TrainConfig c = tiny(dir);
  c.steps = 60;  // may change
  c.eval_episodes = 0;
  EXPECT_TRUE(Trainer(c).resumed());
  c.sac.batch_size = 32;
  EXPECT_THROW(Trainer{c}, std::invalid_argument);
  fs::remove_all(dir);
}

TEST(TrainConfig, YamlRoundTrip) {
  TrainConfig c = tiny("/tmp/x");
  c.sac.activation = nn::ActivationKind::kTanh;
  c.sac.critic_tau = 0.01;
  c.sac.alpha_beta1 = 0.5;
  c.critic_init = "/tmp/c.safetensors";
  const TrainConfig back = train_config_from_yaml(to_yaml(c));
  EXPECT_EQ(to_yaml(back), to_yaml(c));
  EXPECT_EQ(back.sac.activation, nn::ActivationKind::kTanh);
  EXPECT_DOUBLE_EQ(back.sac.critic_tau, 0.01);
  EXPECT_THROW(train_config_from_yaml("task: x\nbogus: 1\n"), std::invalid_argument);
}

}  // namespace
}  // namespace ntk_sac::sac
