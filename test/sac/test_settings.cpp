// The settings table: every setting's text round-trips, config.yaml round-trips and documents
// every key, and bad keys and values are refused with the setting (and the line) named.
#include <gtest/gtest.h>

#include <set>

#include "ntk_sac/sac/settings.h"

namespace ntk_sac::sac {
namespace {

TEST(Settings, NamesAreUniqueAndEveryDefaultRoundTrips) {
  std::set<std::string> names;
  for (const Setting& s : train_settings()) {
    EXPECT_TRUE(names.insert(s.name).second) << s.name;
    if (!s.alias.empty()) {
      EXPECT_TRUE(names.insert(s.alias).second) << s.alias;
    }
    EXPECT_FALSE(s.help.empty()) << s.name;
    TrainConfig c;
    s.set(c, s.default_text());
    EXPECT_EQ(s.get(c), s.default_text()) << s.name;
  }
  EXPECT_GE(names.size(), 30u);
}

TEST(Settings, YamlRoundTripsAndCommentsEveryKey) {
  TrainConfig c;
  c.task = "walker_walk";
  c.out = "/tmp/x";
  c.sac.activation = nn::ActivationKind::kTanh;
  c.sac.critic_tau = 0.01;
  c.sac.alpha_beta1 = 0.5;
  c.sac.hidden = {64, 32, 16};
  c.sac.discount = 0.1 + 0.2;  // not a short decimal: the text must still round-trip exactly
  c.critic_init = "/tmp/c.safetensors";
  c.seed = 18446744073709551615ull;
  const std::string yaml = to_yaml(c);
  const TrainConfig back = train_config_from_yaml(yaml);
  EXPECT_EQ(to_yaml(back), yaml);
  EXPECT_EQ(back.sac.activation, nn::ActivationKind::kTanh);
  EXPECT_EQ(back.sac.discount, 0.1 + 0.2);
  EXPECT_EQ(back.sac.hidden, (std::vector<int>{64, 32, 16}));
  EXPECT_EQ(back.seed, 18446744073709551615ull);
  std::size_t lines = 0, commented = 0;
  for (std::size_t at = 0; at < yaml.size(); at = yaml.find('\n', at) + 1) {
    const std::string line = yaml.substr(at, yaml.find('\n', at) - at);
    if (line.empty()) continue;
    ++lines;
    commented += line.find("  # ") != std::string::npos;
  }
  EXPECT_EQ(lines, train_settings().size());
  EXPECT_EQ(commented, lines);
  // YAML lists are read as the table's comma lists.
  EXPECT_EQ(train_config_from_yaml("hidden: [8, 4]\nactor_betas: [0.5, 0.6]\n").sac.hidden,
            (std::vector<int>{8, 4}));
}

void expect_refused(const std::string& yaml, const std::string& fragment) {
  try {
    train_config_from_yaml(yaml);
    ADD_FAILURE() << "accepted:\n" << yaml;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Settings, BadKeysAndValuesAreNamedWithTheirLine) {
  expect_refused("task: x\nbogus: 1\n", "config.yaml line 2: unknown setting 'bogus'");
  expect_refused("steps: 10\nbatch_size: many\n", "line 2: batch_size: 'many' is not an integer");
  expect_refused("steps: 1e999\n", "steps: '1e999' is not an integer");
  expect_refused("discount: nan\n", "discount: 'nan' is not a finite number");
  expect_refused("learnable_temperature: maybe\n", "'maybe' is not true or false");
  expect_refused("actor_betas: 0.9\n", "actor_betas: '0.9' is not two numbers");
  expect_refused("batch: 3\n", "did you mean batch_size?");
  expect_refused("seed: 1\nseed: 2\n", "line 2: 'seed' given twice");
  expect_refused("activation: sigmoid\n", "activation:");
  expect_refused("- 1\n- 2\n", "not a mapping");
  // A key that is a list or a mapping (found by fuzzing; yaml-cpp's exception escaped).
  expect_refused("? [steps, 2]\n: 1\n", "config.yaml line 1: a setting name expected");
  expect_refused("steps: 10\n? {a: 1}\n: 2\n", "config.yaml line 2: a setting name expected");
}

TEST(Settings, ValidationNamesTheSettingAndTheValue) {
  TrainConfig c;
  c.task = "cartpole_swingup";
  c.out = "/tmp/x";
  c.validate();
  auto expect_invalid = [&](void (*change)(TrainConfig&), const std::string& fragment) {
    TrainConfig bad = c;
    change(bad);
    try {
      bad.validate();
      ADD_FAILURE() << "valid; expected '" << fragment << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_invalid([](TrainConfig& t) { t.sac.critic_tau = 0; }, "critic_tau: must be in (0, 1]");
  expect_invalid([](TrainConfig& t) { t.sac.hidden = {}; }, "hidden: needs at least one");
  expect_invalid([](TrainConfig& t) { t.sac.actor_beta2 = 1; }, "actor_betas: must both be in");
  expect_invalid([](TrainConfig& t) { t.eval_episodes = -1; }, "eval_episodes: must be >= 0");
  expect_invalid([](TrainConfig& t) { t.sac.log_std_min = 3; }, "log_std_min must be below");
  expect_invalid([](TrainConfig& t) { t.task.clear(); }, "task: required");
}

TEST(Settings, LookupByAliasAndDashes) {
  EXPECT_EQ(find_setting("batch").name, "batch_size");
  EXPECT_EQ(find_setting("seed-steps").name, "num_seed_steps");
  EXPECT_EQ(find_setting("critic-lr").name, "critic_lr");
  EXPECT_THROW(find_setting("nonesuch"), std::invalid_argument);
  EXPECT_EQ(find_setting("tau").option(), "--critic-tau");
}

}  // namespace
}  // namespace ntk_sac::sac
