// experiment_node: drives the pipeline of experiment.launch in one roslaunch, through the nodes'
// topics and services:
//   1. waits for the collection simulator to finish its episodes (its get_task_info `done`), then
//      stops the collection's rosbag record (the XML-RPC `shutdown` that `rosnode kill` sends:
//      the recorder closes its bag as on SIGINT) so experience_*.bag is complete and readable;
//   2. writes the initial critic <run_dir>/critic_init.safetensors (pretrain::make_critic with the
//      run's seed and architecture);
//   3. calls the pretraining service on the buffered transitions from that init, which writes
//      pretrained_critic.safetensors and the NTK heatmaps before | after (ntk_before_after.png);
//   4. loads the pretrained critic into one agent and critic_init.safetensors into the other
//      (load_critic, which also starts them): the comparison with vs without pretraining from the
//      same initialisation;
//   5. waits until both have finished (their services disappear), stops their stats recorders,
//      writes <run_dir>/summary.yaml and shuts the launch down (it is required="true").
// The sequence runs on its own thread; the node's spinner stays free. Parameters:
// config/experiment.yaml (every key documented; experiment.launch sets some of them).
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "ntk_sac/PretrainCritic.h"

namespace ntk_sac::ros_nodes {

class ExperimentNode {
 public:
  ExperimentNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~ExperimentNode();

 private:
  void run();
  bool run_steps(std::ofstream& summary);  ///< steps 1-5; false at the first that fails
  bool collect(std::ofstream& summary);
  ntk_sac::PretrainCritic pretrain_request(const std::string& critic_init);
  /// Pretrains from critic_init; `checkpoint` is the pretrained critic.
  bool pretrain(std::ofstream& summary, const std::string& critic_init, std::string& checkpoint);
  bool train(std::ofstream& summary, const std::string& pretrained, const std::string& critic_init);
  bool wait_collection();
  bool wait_gone(const std::vector<std::string>& services);
  /// Stops the rosbag record node `node` and waits until its bag (`prefix`*.bag in `dir`) is
  /// closed; returns the bag's path, or "" with the problem logged.
  std::string stop_recorder(const std::string& node, const std::string& dir,
                            const std::string& prefix);
  /// Writes <run_dir>/critic_init.safetensors; returns its path or throws.
  std::string write_initial_critic();

  ros::NodeHandle nh_, pnh_;
  std::string run_dir_, collect_ns_, pretrain_service_, pretrained_ns_, random_ns_;
  double timeout_ = 0;
  bool stop_recorders_ = true;
  std::uint64_t collected_steps_ = 0;
  std::filesystem::file_time_type started_;  ///< bags older than this are not this run's
  std::thread worker_;
  std::atomic<bool> stop_{false};
};

}  // namespace ntk_sac::ros_nodes
