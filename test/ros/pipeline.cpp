// rostest: experiment.launch end to end (collect -> pretrain service -> two trainings).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "ntk_sac/EpisodeStats.h"
#include "ntk_sac/Transition.h"

namespace fs = std::filesystem;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t count_lines(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) n += !line.empty();
  return n;
}

TEST(Pipeline, RunsEndToEnd) {
  ros::NodeHandle pnh("~");
  std::string run_dir;
  ASSERT_TRUE(pnh.getParam("run_dir", run_dir));
  const fs::path summary = fs::path(run_dir) / "summary.yaml";
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(280);
  // A summary left by an earlier run does not count: it must be written after this test started.
  const auto started = fs::file_time_type::clock::now() - std::chrono::seconds(2);
  const auto fresh = [&] {
    std::error_code ec;
    const auto t = fs::last_write_time(summary, ec);
    return !ec && t >= started && read(summary).find("\ntrain:") != std::string::npos;
  };
  while (ros::WallTime::now() < end && !fresh()) {
    ros::WallDuration(0.5).sleep();
  }
  const std::string text = read(summary);
  ASSERT_TRUE(fresh()) << "no new summary.yaml with a train section:\n" << text;
  EXPECT_NE(text.find("success: true"), std::string::npos) << text;
  EXPECT_TRUE(fs::is_regular_file(fs::path(run_dir) / "pretrained_critic.safetensors"));
  for (const char* sub : {"sac_pretrained", "sac_random"}) {
    const fs::path dir = fs::path(run_dir) / sub;
    EXPECT_TRUE(fs::is_regular_file(dir / "checkpoint.safetensors")) << dir;
    EXPECT_TRUE(fs::is_regular_file(dir / "critic.safetensors")) << dir;
    EXPECT_EQ(count_lines(dir / "eval.csv"), 3u) << dir;  // header, step 1000, final 1200
  }
  // The experience bag (rosbag record closes it when the launch ends, after this test).
  bool found = false;
  for (const auto& e : fs::directory_iterator(run_dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("experience", 0) == 0) found = true;
  }
  EXPECT_TRUE(found) << "no experience bag in " << run_dir;
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "pipeline_test");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  const int result = RUN_ALL_TESTS();
  ros::shutdown();
  return result;
}
