// random_agent: answers every observation of sim_node with a uniform random action in [-1, 1]
// (the policy of `ntk_sac collect` and of SAC's seed steps). Used by collect.launch and to measure
// lockstep throughput through ROS. Parameters: config/random_agent.yaml.
#pragma once

#include <ros/ros.h>

#include <cstdint>
#include <random>

#include "ntk_sac/Action.h"
#include "ntk_sac/Observation.h"
#include "ntk_sac/TaskInfo.h"

namespace ntk_sac::ros_nodes {

class RandomAgent {
 public:
  RandomAgent(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~RandomAgent();

 private:
  void on_task_info(const ntk_sac::TaskInfo::ConstPtr& msg);
  void on_observation(const ntk_sac::Observation::ConstPtr& msg);
  void report(const char* what);

  ros::NodeHandle nh_, pnh_;
  ros::Subscriber info_sub_, obs_sub_;
  ros::Publisher action_pub_;
  std::uint64_t seed_ = 0;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<float> uniform_{-1.0f, 1.0f};
  int action_dim_ = -1;
  long long max_steps_ = 0;
  double report_every_ = 10.0;
  bool shutdown_when_done_ = true;
  long long steps_ = 0;
  long long episodes_ = 0;
  bool done_ = false;
  ros::WallTime start_, last_report_;
  long long last_report_steps_ = 0;
  ntk_sac::Action action_;
};

}  // namespace ntk_sac::ros_nodes
