// rostest: experiment.launch end to end (collect -> pretrain service -> two trainings): the files
// of the run directory, the shared initialisation of the two runs, the heatmaps, and `rosbag info`
// and `rosbag play` on every bag the launch wrote.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/run_files.h"
#include "graph_helpers.h"
#include "ntk_sac/EpisodeStats.h"
#include "ntk_sac/NtkStats.h"
#include "ntk_sac/TrainStats.h"
#include "ntk_sac/Transition.h"
#include "ntk_sac/bag/transition_bag.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/pretrain/critic_io.h"
#include "ntk_sac/pretrain/experience.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/tasks/image.h"

namespace fs = std::filesystem;
using ntk_sac::test::Collector;
using ntk_sac::test::read_file;

namespace {

std::size_t count_lines(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) n += !line.empty();
  return n;
}

/// Runs a shell command; returns its exit status and puts its output (stdout + stderr) in `out`.
int run(const std::string& command, std::string& out) {
  out.clear();
  std::FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// The same parameters (names, shapes, bytes) in two checkpoints; metadata may differ.
void expect_same_parameters(const fs::path& a, const fs::path& b) {
  SCOPED_TRACE(a.string() + " vs " + b.string());
  const auto x = ntk_sac::nn::load_safetensors(a.string());
  const auto y = ntk_sac::nn::load_safetensors(b.string());
  ASSERT_EQ(x.tensors().size(), y.tensors().size());
  ASSERT_FALSE(x.tensors().empty());
  for (const auto& [name, t] : x.tensors()) {
    ASSERT_TRUE(y.contains(name)) << name;
    const auto& u = y.tensors().at(name);
    EXPECT_EQ(t.shape, u.shape) << name;
    EXPECT_TRUE(t.bytes == u.bytes) << name << " differs";
  }
}

/// Messages per topic of a bag, through rosbag's C++ API.
std::map<std::string, std::size_t> bag_counts(const std::string& path) {
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  rosbag::View view(bag);
  std::map<std::string, std::size_t> counts;
  for (const rosbag::MessageInstance& m : view) ++counts[m.getTopic()];
  return counts;
}

/// `rosbag info` and `rosbag play` (every topic remapped under /replay) work on the bag: every
/// message recorded is played back.
void expect_info_and_play(ros::NodeHandle& nh, const std::string& path) {
  SCOPED_TRACE(path);
  ASSERT_TRUE(fs::is_regular_file(path));
  std::string out;
  ASSERT_EQ(run("rosbag info " + path, out), 0) << out;
  EXPECT_NE(out.find("messages:"), std::string::npos) << out;
  EXPECT_EQ(out.find("unindexed"), std::string::npos) << out;

  const auto counts = bag_counts(path);
  ASSERT_FALSE(counts.empty());
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  rosbag::View view(bag);
  std::map<std::string, std::string> types;
  for (const auto* c : view.getConnections()) types[c->topic] = c->datatype;
  std::vector<std::unique_ptr<Collector<ntk_sac::Transition>>> transitions;
  std::vector<std::unique_ptr<Collector<ntk_sac::EpisodeStats>>> episodes;
  std::vector<std::unique_ptr<Collector<ntk_sac::TrainStats>>> train;
  std::vector<std::unique_ptr<Collector<ntk_sac::NtkStats>>> ntk;
  std::string remaps;
  for (const auto& [topic, type] : types) {
    const std::string to = "/replay" + topic;
    remaps += " " + topic + ":=" + to;
    if (type == "ntk_sac/Transition")
      transitions.push_back(std::make_unique<Collector<ntk_sac::Transition>>(nh, to, 1000000));
    else if (type == "ntk_sac/EpisodeStats")
      episodes.push_back(std::make_unique<Collector<ntk_sac::EpisodeStats>>(nh, to, 1000000));
    else if (type == "ntk_sac/TrainStats")
      train.push_back(std::make_unique<Collector<ntk_sac::TrainStats>>(nh, to, 1000000));
    else if (type == "ntk_sac/NtkStats")
      ntk.push_back(std::make_unique<Collector<ntk_sac::NtkStats>>(nh, to, 1000000));
    else
      ADD_FAILURE() << "unexpected type " << type << " on " << topic;
  }
  // Kept alive past the bag's end (-k) until everything has arrived: a player that exits at
  // once can drop what its publishers have not sent yet, and on a loaded machine it does.
  const std::string play =
      "exec rosbag play -q -k --immediate --queue=1000000 --wait-for-subscribers " + path + remaps;
  const pid_t player = fork();
  ASSERT_GE(player, 0) << "fork";
  if (player == 0) {
    execl("/bin/sh", "sh", "-c", play.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  struct StopPlayer {
    pid_t pid;
    ~StopPlayer() {
      kill(pid, SIGINT);
      int status = 0;
      waitpid(pid, &status, 0);
    }
  } stop_player{player};
  std::size_t want = 0, got = 0;
  for (const auto& [topic, n] : counts) want += n;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(60);
  do {
    got = 0;
    for (auto& c : transitions) got += c->size();
    for (auto& c : episodes) got += c->size();
    for (auto& c : train) got += c->size();
    for (auto& c : ntk) got += c->size();
    if (got >= want) break;
    ros::WallDuration(0.1).sleep();
  } while (ros::WallTime::now() < end);
  EXPECT_EQ(got, want) << "messages played back vs recorded";
}

TEST(Pipeline, RunsEndToEnd) {
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  std::string run_dir;
  ASSERT_TRUE(pnh.getParam("run_dir", run_dir));
  const fs::path dir(run_dir);
  const fs::path summary = dir / "summary.yaml";
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(280);
  // A summary left by an earlier run does not count: it must be written after this test started.
  const auto started = fs::file_time_type::clock::now() - std::chrono::seconds(2);
  const auto fresh = [&] {
    std::error_code ec;
    const auto t = fs::last_write_time(summary, ec);
    return !ec && t >= started && read_file(summary).find("\ndone: true") != std::string::npos;
  };
  while (ros::WallTime::now() < end && !fresh()) {
    ros::WallDuration(0.5).sleep();
  }
  const std::string text = read_file(summary);
  ASSERT_TRUE(fresh()) << "no new complete summary.yaml:\n" << text;
  const YAML::Node s = YAML::LoadFile(summary.string());
  // Both agents trained the critic activation the launch was given (relu unless ~activation).
  std::string activation = "relu";
  pnh.getParam("activation", activation);
  for (const char* agent : {"sac_pretrained", "sac_random"})
    EXPECT_EQ(
        YAML::LoadFile((dir / agent / "config.yaml").string())["activation"].as<std::string>(),
        activation)
        << agent;
  EXPECT_TRUE(s["pretrain"]["success"].as<bool>()) << text;
  const fs::path init = dir / "critic_init.safetensors";
  const fs::path pretrained = dir / "pretrained_critic.safetensors";
  ASSERT_TRUE(fs::is_regular_file(init));
  ASSERT_TRUE(fs::is_regular_file(pretrained));
  for (const char* sub : {"sac_pretrained", "sac_random"}) {
    const fs::path d = dir / sub;
    EXPECT_TRUE(fs::is_regular_file(d / "checkpoint.safetensors")) << d;
    EXPECT_TRUE(fs::is_regular_file(d / "critic.safetensors")) << d;
    EXPECT_EQ(count_lines(d / "eval.csv"), 3u) << d;  // header, step 1000, final 1200
  }

  // The comparison: both runs start from the same initialisation, one of them pretrained first.
  EXPECT_EQ(s["pretrain"]["init"].as<std::string>(), init.string());
  EXPECT_EQ(s["train"]["random_critic_init"].as<std::string>(), init.string());
  EXPECT_EQ(ntk_sac::nn::load_safetensors(pretrained.string()).meta("pretrain.init"),
            init.string());
  // What the agents really started from (agent_node writes it before its first action).
  expect_same_parameters(init, dir / "sac_random" / "critic_init.safetensors");
  expect_same_parameters(pretrained, dir / "sac_pretrained" / "critic_init.safetensors");

  // The NTK heatmaps before | after: byte for byte the PNG `ntk_sac ntk --critic critic_init
  // --critic pretrained --bag <experience> --n 64 --png` draws (64: pretrain_node's probe_n; both
  // sample with seed 0 by default).
  const fs::path png = dir / "ntk_before_after.png";
  EXPECT_EQ(s["pretrain"]["heatmap"].as<std::string>(), png.string());
  EXPECT_EQ(s["pretrain"]["ntk_probe"].as<std::string>().rfind("random 64 of ", 0), 0u)
      << s["pretrain"]["ntk_probe"].as<std::string>();
  ASSERT_TRUE(fs::is_regular_file(png));
  {
    ntk_sac::bag::ReadOptions any_topic;
    any_topic.topic.clear();
    const auto e =
        ntk_sac::bag::read_experience({s["collect"]["bag"].as<std::string>()}, any_topic);
    const auto x = ntk_sac::pretrain::gather_rows<double>(
        e.state_action, ntk_sac::pretrain::probe_indices(e, 64, 0));
    auto before = ntk_sac::pretrain::load_critic<double>(init.string());
    auto after = ntk_sac::pretrain::load_critic<double>(pretrained.string());
    const fs::path want = dir / "ntk_before_after_from_files.png";
    ntk_sac::tasks::write_png(
        want.string(), ntk_sac::pretrain::kernel_heatmap({ntk_sac::pretrain::ntk(before.q[0], x),
                                                          ntk_sac::pretrain::ntk(after.q[0], x)}));
    EXPECT_EQ(read_file(png), read_file(want));
  }

  // Every bag is closed (experiment_node stopped the recorders) and readable by rosbag.
  const std::string experience = s["collect"]["bag"].as<std::string>();
  EXPECT_EQ(fs::path(experience).parent_path(), dir);
  const auto counts = bag_counts(experience);
  ASSERT_EQ(counts.size(), 1u);  // rosbag record keeps the name as given: "transition"
  EXPECT_EQ(counts.begin()->second, s["collect"]["steps"].as<std::size_t>())
      << "rosbag record lost transitions";
  for (const std::string& bag : {experience, s["train"]["pretrained_bag"].as<std::string>(),
                                 s["train"]["random_bag"].as<std::string>()}) {
    expect_info_and_play(nh, bag);
  }
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    EXPECT_NE(e.path().extension(), ".active") << e.path() << " was never closed";
  }
}

}  // namespace

int main(int argc, char** argv) {
  return ntk_sac::test::run_graph_tests(argc, argv, "pipeline_test", 2);
}
