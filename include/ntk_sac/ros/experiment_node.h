// experiment_node: drives the pipeline of experiment.launch in one roslaunch, through the nodes'
// topics and services only: waits for the collection simulator to finish its episodes (its
// get_task_info `done`), calls the pretraining service on the buffered transitions, loads the
// pretrained critic into one agent (load_critic) and starts the agent with the random critic
// (start), waits until both have finished (their services disappear), writes
// <run_dir>/summary.yaml and shuts the launch down (it is required="true"), which closes the bags.
// The sequence runs on its own thread; the node's spinner stays free. Parameters:
// config/experiment.yaml.
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

namespace ntk_sac::ros_nodes {

class ExperimentNode {
 public:
  ExperimentNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~ExperimentNode();

 private:
  void run();
  bool wait_collection();
  bool wait_gone(const std::vector<std::string>& services);

  ros::NodeHandle nh_, pnh_;
  std::string run_dir_, collect_ns_, pretrain_service_, pretrained_ns_, random_ns_;
  double timeout_ = 0;
  std::thread worker_;
  std::atomic<bool> stop_{false};
};

}  // namespace ntk_sac::ros_nodes
