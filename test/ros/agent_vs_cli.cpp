// rostest: agent_node (through sim_node's topics, in lockstep) and `ntk_sac train` (in process)
// with the same settings write the same eval.csv, train.csv and episodes.csv; so does an
// agent_node interrupted by SIGINT and started again on its run directory.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "common/run_files.h"
#include "graph_helpers.h"
#include "ntk_sac/TrainStats.h"
#include "ntk_sac/Transition.h"
#include "ntk_sac/bag/transition_bag.h"
#include "ntk_sac/nn/safetensors.h"

namespace fs = std::filesystem;

namespace {
using ntk_sac::test::as_params;
using ntk_sac::test::cli_train;
using ntk_sac::test::expect_same_logs;
using ntk_sac::test::read_file;
using ntk_sac::test::run_finished;
using ntk_sac::test::settings_of;
using ntk_sac::test::sibling;
using ntk_sac::test::spawn;
using ntk_sac::test::wait_exit;

// The tool's run of the same settings, in run_dir/cli.
fs::path cli_run(const fs::path& run_dir, const std::string& settings) {
  const fs::path out = run_dir / "cli", log = run_dir / "cli.log";
  EXPECT_EQ(cli_train("--task cartpole_balance", out, settings, log), 0) << read_file(log);
  return out;
}

void expect_same_run(const fs::path& a, const fs::path& b) {
  expect_same_logs(a, b);
  EXPECT_EQ(read_file(a / "critic.safetensors"), read_file(b / "critic.safetensors"));
}

using AgentVsCli = ntk_sac::test::RunDirTest;

TEST_F(AgentVsCli, AgentNodeWritesTheToolsRun) {
  const fs::path straight = run_dir_ / "straight";
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(120);
  while (!run_finished(straight) && ros::WallTime::now() < end) ros::WallDuration(0.2).sleep();
  ASSERT_TRUE(run_finished(straight)) << "agent_node did not finish its run in " << straight;
  fs::remove_all(run_dir_ / "cli");
  expect_same_run(cli_run(run_dir_, settings_), straight);
}

TEST_F(AgentVsCli, InterruptedAndResumedAgentNodeWritesTheSameRun) {
  const fs::path out = run_dir_ / "resumed";
  fs::remove_all(out);
  std::vector<std::string> args{sibling("agent_node").string(), "__name:=agent", "__ns:=/resume",
                                "_out:=" + out.string()};
  for (const std::string& param : as_params(settings_of(settings_))) args.push_back(param);
  ros::NodeHandle nh("/resume");
  ntk_sac::test::Collector<ntk_sac::TrainStats> stats(nh, "train_stats");
  const pid_t first = spawn(args);
  ASSERT_GE(stats.wait_for([](const ntk_sac::TrainStats& s) { return s.step >= 1300; }, 60.0), 0);
  kill(first, SIGINT);  // wherever it is: mid-episode, between steps
  EXPECT_EQ(wait_exit(first, 30.0), 0);
  ASSERT_TRUE(fs::exists(out / "checkpoint.safetensors"));
  const auto checkpoint = ntk_sac::nn::load_safetensors((out / "checkpoint.safetensors").string());
  EXPECT_EQ(checkpoint.meta("loop.done"), "0");
  EXPECT_GE(std::stoll(checkpoint.meta("loop.step")), 1300);

  const pid_t second = spawn(args);
  EXPECT_EQ(wait_exit(second, 120.0), 0);  // shutdown_when_done
  ASSERT_TRUE(run_finished(out));
  if (!fs::exists(run_dir_ / "cli" / "checkpoint.safetensors")) cli_run(run_dir_, settings_);
  expect_same_run(run_dir_ / "cli", out);
}

TEST_F(AgentVsCli, SimNodeWithRandomAgentRecordsWhatCollectWrites) {
  ros::NodeHandle nh("/collect");
  ntk_sac::test::Collector<ntk_sac::Transition> live(nh, "transition", 100000);
  // The simulator waits for this subscriber, then runs its two episodes.
  ASSERT_GE(live.wait_for(
                [](const ntk_sac::Transition& t) { return t.episode == 1 && t.truncated; }, 60.0),
            0);
  const fs::path bag = run_dir_ / "collect.bag";
  fs::create_directories(run_dir_);
  ASSERT_EQ(std::system((sibling("ntk_sac").string() +
                         " collect --task cartpole_balance --episodes 2 --seed 5 --out " +
                         bag.string() + " > /dev/null")
                            .c_str()),
            0);
  const auto tool = ntk_sac::bag::read_transitions({bag.string()}).transitions;
  ASSERT_EQ(tool.size(), 2000u);
  ASSERT_GE(live.size(), tool.size());
  for (std::size_t i = 0; i < tool.size(); ++i) {
    const ntk_sac::Transition m = live.at(i);
    ASSERT_EQ(m.episode, tool[i].episode) << i;
    ASSERT_EQ(m.step, tool[i].step) << i;
    ASSERT_EQ(m.observation, tool[i].observation) << "transition " << i;
    ASSERT_EQ(m.action, tool[i].action) << "transition " << i;
    ASSERT_EQ(m.reward, tool[i].reward) << "transition " << i;
  }
}

}  // namespace

int main(int argc, char** argv) {
  return ntk_sac::test::run_graph_tests(argc, argv, "agent_vs_cli_test", 2);
}
