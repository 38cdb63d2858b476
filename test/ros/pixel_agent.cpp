// rostest: agent_node training from sim_node's camera images, in lockstep, writes the same run as
// `ntk_sac train --pixels` with the same settings (frames rendered in process); frames of another
// size on the image topic stop it with a message naming both sizes.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <filesystem>
#include <string>
#include <vector>

#include "common/run_files.h"
#include "graph_helpers.h"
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

using PixelAgent = ntk_sac::test::RunDirTest;

TEST_F(PixelAgent, AgentNodeFromImagesWritesTheToolsRun) {
  const fs::path straight = run_dir_ / "straight", cli = run_dir_ / "cli";
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(150);
  while (!run_finished(straight) && ros::WallTime::now() < end) ros::WallDuration(0.2).sleep();
  ASSERT_TRUE(run_finished(straight)) << "agent_node did not finish its run in " << straight;
  fs::remove_all(cli);
  const fs::path log = run_dir_ / "cli.log";
  ASSERT_EQ(cli_train("--task cartpole_balance --action-repeat 8", cli, settings_, log), 0)
      << read_file(log);
  expect_same_logs(cli, straight);
  const auto a = ntk_sac::nn::load_safetensors((cli / "checkpoint.safetensors").string());
  const auto b = ntk_sac::nn::load_safetensors((straight / "checkpoint.safetensors").string());
  ASSERT_EQ(a.meta("format"), "ntk_sac.pixel_sac_agent");
  for (const char* name : {"critic.encoder.convs.0.weight", "critic.Q1.trunk.0.weight",
                           "actor.trunk.0.weight", "decoder.fc.weight", "replay.frames"})
    EXPECT_EQ(a.tensors().at(name).bytes, b.tensors().at(name).bytes) << name;
}

TEST_F(PixelAgent, FramesOfAnotherSizeAreRefusedNamingBoth) {
  const fs::path out = run_dir_ / "wrong";
  const std::string log = (run_dir_ / "wrong.log").string();
  fs::create_directories(run_dir_);
  std::vector<std::string> args{sibling("agent_node").string(), "__name:=agent", "__ns:=/wrong",
                                "_out:=" + out.string()};
  for (const std::string& param : as_params(settings_of(settings_))) args.push_back(param);
  EXPECT_EQ(wait_exit(spawn(args, log), 60.0), 1);
  const std::string text = read_file(log);
  EXPECT_NE(text.find("a 24x24 rgb8 frame"), std::string::npos) << text;
  EXPECT_NE(text.find("the pixel agent needs 16x16 rgb8"), std::string::npos) << text;
}

}  // namespace

int main(int argc, char** argv) {
  return ntk_sac::test::run_graph_tests(argc, argv, "pixel_agent_test", 2);
}
