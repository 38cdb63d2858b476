// rostest: agent_node with sim_node on cartpole (tiny networks, few seed steps), through the real
// topics and services. The agent starts with autostart: false, so the critic services are
// exercised before training, then it trains in lockstep.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "graph_helpers.h"
#include "ntk_sac/Action.h"
#include "ntk_sac/EpisodeStats.h"
#include "ntk_sac/GetTaskInfo.h"
#include "ntk_sac/LoadCritic.h"
#include "ntk_sac/NtkStats.h"
#include "ntk_sac/Observation.h"
#include "ntk_sac/SaveCheckpoint.h"
#include "ntk_sac/TrainStats.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/critic.h"
#include "std_srvs/Trigger.h"

namespace fs = std::filesystem;
using ntk_sac::test::Collector;

namespace {

std::string write_critic(const std::string& path, std::vector<int> hidden, int obs_dim = 5) {
  ntk_sac::sac::CriticSpec spec;
  spec.obs_dim = obs_dim;
  spec.action_dim = 1;
  spec.hidden = std::move(hidden);
  ntk_sac::sac::DoubleQCritic critic(spec);
  std::mt19937_64 rng(11);
  critic.initialize(rng);
  ntk_sac::sac::save_critic(path, critic);
  return path;
}

bool load_critic(const std::string& path, std::string* message) {
  ntk_sac::LoadCritic srv;
  srv.request.path = path;
  EXPECT_TRUE(ros::service::call("/rl/agent/load_critic", srv));
  *message = srv.response.message;
  return srv.response.success;
}

TEST(AgentNode, CriticServicesLockstepTrainingAndCheckpoint) {
  ros::NodeHandle nh("/rl");
  Collector<ntk_sac::Observation> obs(nh, "observation", 100000);
  Collector<ntk_sac::Action> actions(nh, "action", 100000);
  Collector<ntk_sac::EpisodeStats> episodes(nh, "episode_stats");
  Collector<ntk_sac::TrainStats> train(nh, "train_stats");
  Collector<ntk_sac::NtkStats> ntk(nh, "ntk_stats");
  ASSERT_TRUE(ros::service::waitForService("/rl/get_task_info", ros::Duration(20)));
  ASSERT_TRUE(ros::service::waitForService("/rl/agent/load_critic", ros::Duration(20)));
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(10);
  while ((obs.publishers() == 0 || actions.publishers() == 0 || episodes.publishers() == 0 ||
          train.publishers() == 0) &&
         ros::WallTime::now() < end)
    ros::WallDuration(0.01).sleep();
  ASSERT_GT(actions.publishers(), 0u);
  ros::WallDuration(0.5).sleep();

  char tmpl[] = "/tmp/ntk_sac_rostest_agent_XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string dir = tmpl;

  // autostart: false, so nothing is acted before a critic is loaded (or ~start).
  EXPECT_EQ(actions.size(), 0u);

  // A critic of another architecture (and a missing file) is refused with a clear message.
  std::string message;
  EXPECT_FALSE(load_critic(write_critic(dir + "/wide.safetensors", {64, 64}), &message));
  EXPECT_NE(message.find("64,64"), std::string::npos) << message;
  EXPECT_NE(message.find("32,32"), std::string::npos) << message;
  EXPECT_FALSE(load_critic(write_critic(dir + "/obs7.safetensors", {32, 32}, 7), &message));
  EXPECT_NE(message.find("obs 7"), std::string::npos) << message;
  EXPECT_FALSE(load_critic(dir + "/missing.safetensors", &message));
  EXPECT_NE(message.find("missing.safetensors"), std::string::npos) << message;
  ros::WallDuration(0.3).sleep();
  EXPECT_EQ(actions.size(), 0u) << "a refused critic must not start training";

  // The right architecture is accepted and starts training.
  EXPECT_TRUE(load_critic(write_critic(dir + "/right.safetensors", {32, 32}), &message)) << message;

  // Training: statistics after the seed steps, with updates.
  ASSERT_GE(train.wait_for([](const ntk_sac::TrainStats& s) { return s.updates > 0; }, 20.0), 0);
  const ntk_sac::TrainStats s = train.last();
  EXPECT_EQ(s.step % 100, 0u);
  EXPECT_GT(s.steps_per_second, 0.0);
  EXPECT_TRUE(std::isfinite(s.critic_loss));
  EXPECT_GT(s.alpha, 0.0);

  // Once updates ran, loading a critic is refused.
  EXPECT_FALSE(load_critic(dir + "/right.safetensors", &message));
  EXPECT_NE(message.find("training has started"), std::string::npos) << message;

  // Episode statistics: a training episode of 1000 steps, then an evaluation episode.
  ASSERT_GE(episodes.wait_for([](const ntk_sac::EpisodeStats& e) { return !e.eval; }, 20.0), 0);
  const ntk_sac::EpisodeStats first = episodes.at(0);
  EXPECT_FALSE(first.eval);
  EXPECT_EQ(first.task, "cartpole_swingup");
  EXPECT_EQ(first.length, 1000u);
  EXPECT_EQ(first.total_steps, 1000u);
  EXPECT_TRUE(std::isfinite(first.episode_return));
  EXPECT_GE(first.episode_return, 0.0);
  ASSERT_GE(episodes.wait_for([](const ntk_sac::EpisodeStats& e) { return e.eval; }, 20.0), 0);
  const ntk_sac::EpisodeStats eval = episodes.at(1);
  EXPECT_TRUE(eval.eval);
  EXPECT_EQ(eval.length, 1000u);
  EXPECT_EQ(eval.total_steps, 1000u);  // evaluation steps are not training steps
  EXPECT_EQ(eval.episode, first.episode + 1);

  // Checkpoints go into the run directory only.
  std::string out;
  ASSERT_TRUE(ros::param::get("~out", out));
  ntk_sac::SaveCheckpoint elsewhere;
  elsewhere.request.directory = dir + "/ckpt";
  ASSERT_TRUE(ros::service::call("/rl/agent/save_checkpoint", elsewhere));
  EXPECT_FALSE(elsewhere.response.success);
  EXPECT_NE(elsewhere.response.message.find("run directory"), std::string::npos);
  ntk_sac::SaveCheckpoint save;
  ASSERT_TRUE(ros::service::call("/rl/agent/save_checkpoint", save));
  ASSERT_TRUE(save.response.success) << save.response.message;
  EXPECT_EQ(save.response.directory, out);
  const std::string critic_path = out + "/critic.safetensors";
  const std::string agent_path = out + "/checkpoint.safetensors";
  ASSERT_TRUE(fs::is_regular_file(critic_path));
  ASSERT_TRUE(fs::is_regular_file(agent_path));
  {
    const ntk_sac::sac::DoubleQCritic c = ntk_sac::sac::load_critic(critic_path);
    EXPECT_EQ(c.spec().obs_dim, 5);
    EXPECT_EQ(c.spec().action_dim, 1);
    EXPECT_EQ(c.spec().hidden, (std::vector<int>{32, 32}));
    ntk_sac::sac::SacConfig config;
    config.hidden = {32, 32};
    config.batch_size = 32;
    config.num_seed_steps = 200;
    config.replay_capacity = 20000;
    ntk_sac::sac::SacAgent agent(5, 1, config, 1);
    const ntk_sac::nn::SafeTensors st = ntk_sac::nn::load_safetensors(agent_path);
    EXPECT_NO_THROW(agent.load(st, true));
    EXPECT_EQ(st.metadata.at("task"), "cartpole_swingup");
    EXPECT_GE(std::stoll(st.metadata.at("loop.step")), 1000);
    EXPECT_EQ(st.metadata.at("format"), "ntk_sac.sac_agent");
  }
  // The NTK monitor: a message per ntk.csv row (ntk_every 200), from the critic before the first
  // update on, with the values of the row.
  ASSERT_GE(ntk.wait_for([](const ntk_sac::NtkStats& m) { return m.updates >= 400; }, 20.0), 0);
  {
    std::ifstream csv(out + "/ntk.csv");
    std::string header, row;
    ASSERT_TRUE(std::getline(csv, header));
    for (std::size_t i = 0; i < 3; ++i) {
      ASSERT_TRUE(std::getline(csv, row)) << "ntk.csv row " << i;
      const ntk_sac::NtkStats m = ntk.at(i);
      EXPECT_EQ(m.updates, 200 * i);
      EXPECT_EQ(m.step, 200 + 200 * i);  // the first update is due after the 200 seed steps
      EXPECT_EQ(m.metrics.n, 64u);
      EXPECT_TRUE(std::isfinite(m.td_interference));
      EXPECT_GT(m.metrics.ratio, 0.0);
      char expected[64];
      std::snprintf(expected, sizeof expected, "%llu,%llu,",
                    static_cast<unsigned long long>(m.step),
                    static_cast<unsigned long long>(m.updates));
      EXPECT_EQ(row.rfind(expected, 0), 0u) << row;
      EXPECT_NEAR(std::stod(row.substr(std::strlen(expected))), m.metrics.mean_diagonal,
                  1e-6 * m.metrics.mean_diagonal)
          << row;
    }
  }
  // The run directory is the one `ntk_sac train` writes.
  for (const char* file :
       {"config.yaml", "eval.csv", "train.csv", "episodes.csv", "critic_init.safetensors",
        "actor.safetensors", "ntk.csv", "ntk_probe.safetensors"})
    EXPECT_TRUE(fs::is_regular_file(fs::path(out) / file)) << file;

  // Lockstep: every action answers an observation of the same (episode, step), once, in order,
  // and the simulator rejected none of them.
  ntk_sac::GetTaskInfo info;
  ASSERT_TRUE(ros::service::call("/rl/get_task_info", info));
  EXPECT_EQ(info.response.rejected_actions, 0u);
  const std::size_t n_actions = actions.size();
  ASSERT_GE(n_actions, 2000u);
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> seen;
  const std::size_t n_obs = obs.size();
  for (std::size_t i = 0; i < n_obs; ++i) {
    const ntk_sac::Observation o = obs.at(i);
    seen[{o.episode, o.step}] += 1;
  }
  std::pair<std::uint32_t, std::uint32_t> previous{0, 0};
  for (std::size_t i = 0; i < n_actions; ++i) {
    const ntk_sac::Action a = actions.at(i);
    const std::pair<std::uint32_t, std::uint32_t> key{a.episode, a.step};
    if (i > 0) {
      ASSERT_TRUE(key > previous) << "action " << i << " for (" << a.episode << ", " << a.step
                                  << ") after (" << previous.first << ", " << previous.second
                                  << ")";
      if (key.first == previous.first) {
        ASSERT_EQ(key.second, previous.second + 1);
      }
    }
    EXPECT_EQ(a.action.size(), 1u);
    EXPECT_TRUE(a.action[0] >= -1.0f && a.action[0] <= 1.0f);
    if (key <= std::prev(seen.end())->first) {
      ASSERT_EQ(seen.count(key), 1u) << "no observation for action " << i;
      // Step 0 is published by the agent's reset (and, for the first episode, at the start and
      // while the agent waits for its critic); every later step once: none is resent.
      if (a.step > 0) {
        EXPECT_EQ(seen[key], 1) << "observation resent for action " << i;
      }
    }
    previous = key;
  }
  // Every training/eval episode's steps were all answered: 1000 actions for episodes 0 and 1.
  std::map<std::uint32_t, int> per_episode;
  for (std::size_t i = 0; i < n_actions; ++i) per_episode[actions.at(i).episode] += 1;
  EXPECT_EQ(per_episode[first.episode], 1000);
  EXPECT_EQ(per_episode[eval.episode], 1000);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

ntk_sac::sac::DoubleQCritic critic_of(const std::string& path) {
  return ntk_sac::sac::load_critic(path);
}

// An agent of our own on the second simulator, from the critic_init parameter.
std::vector<std::string> rl2_agent(const std::string& out, const std::string& critic_init) {
  return {ntk_sac::test::sibling("agent_node").string(),
          "__name:=agent",
          "__ns:=/rl2",
          "_hidden:=[32,32]",
          "_batch_size:=32",
          "_num_seed_steps:=100",
          "_steps:=300",
          "_eval_episodes:=0",
          "_autostart:=false",
          "_critic_init:=" + critic_init,
          "_out:=" + out};
}

TEST(AgentNode, CriticInitParameterAndStartService) {
  char tmpl[] = "/tmp/ntk_sac_rostest_agent_init_XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string dir = tmpl;
  const std::string init = write_critic(dir + "/init.safetensors", {32, 32});
  ros::NodeHandle nh("/rl2");
  Collector<ntk_sac::Action> actions(nh, "action", 100000);
  const pid_t agent = ntk_sac::test::spawn(rl2_agent(dir + "/run", init));
  ASSERT_TRUE(ros::service::waitForService("/rl2/agent/start", ros::Duration(20)));
  ros::WallDuration(0.5).sleep();
  EXPECT_EQ(actions.size(), 0u) << "autostart false: no action before ~start";
  // The run starts from the given critic, before any update.
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(20);
  while (!fs::exists(dir + "/run/critic_init.safetensors") && ros::WallTime::now() < end)
    ros::WallDuration(0.05).sleep();
  const auto started_from = critic_of(dir + "/run/critic_init.safetensors");
  EXPECT_EQ(ntk_sac::nn::VectorF(started_from.parameters()),
            ntk_sac::nn::VectorF(critic_of(init).parameters()));
  std_srvs::Trigger start;
  ASSERT_TRUE(ros::service::call("/rl2/agent/start", start));
  EXPECT_TRUE(start.response.success);
  EXPECT_EQ(ntk_sac::test::wait_exit(agent, 60.0), 0);  // 300 steps, then shutdown_when_done
  EXPECT_EQ(actions.size(), 300u);
  const auto st = ntk_sac::nn::load_safetensors(dir + "/run/checkpoint.safetensors");
  EXPECT_EQ(st.meta("loop.done"), "1");
  EXPECT_EQ(st.meta("loop.step"), "300");
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(AgentNode, ACriticOfTheWrongArchitectureEndsTheNodeWithAnError) {
  char tmpl[] = "/tmp/ntk_sac_rostest_agent_wrong_XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string dir = tmpl;
  const std::string wide = write_critic(dir + "/wide.safetensors", {64, 64});
  const pid_t agent = ntk_sac::test::spawn(rl2_agent(dir + "/run", wide));
  EXPECT_EQ(ntk_sac::test::wait_exit(agent, 30.0), 1);
  EXPECT_FALSE(fs::exists(dir + "/run/checkpoint.safetensors"));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace

int main(int argc, char** argv) {
  return ntk_sac::test::run_graph_tests(argc, argv, "agent_node_test", 2);
}
