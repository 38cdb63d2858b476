// pretrain_node: critic conditioning (Algorithm 1, pretrain/pretrainer.h) as the ROS service
// ~pretrain_critic (ntk_sac/PretrainCritic.srv).
//
// Experience comes from the request's bags (the bag library's bag::read_experience: every
// ntk_sac/Transition topic, type/md5, task, dimensions and finite values checked, a truncated bag
// read up to the damage), or, when it names none, from the ntk_sac/Transition messages the node
// has buffered from `transition` (so `rosbag play experience.bag` replays a bag into it, and a
// live sim_node feeds it). The subscriber's queue holds buffer_capacity messages, so that a replay
// faster than the buffering loses nothing here (pretrain.launch gives rosbag play as large a
// queue). Buffered experience is audited per (episode, step): steps repeated (a second replay)
// are dropped, steps missing inside an episode are counted; both are reported in the response
// and logged as warnings. Pairs join only consecutive steps of an episode. ~clear_buffer
// (std_srvs/Trigger) empties the buffer. With `heatmap` set, the NTK heatmaps of head 1 before and
// after are written as one PNG (pretrain::kernel_heatmap of the result's kernels). Every check
// happens before any work: a second request while one runs, bad numbers, a missing or wrong bag, an
// output path outside `output_dir`, an unreadable init checkpoint are refused with success = false
// and a message, as is a task preset that cannot be read. Hyperparameters: the explicit value
// (non-zero, or named in `given`), else the task preset config/tasks/<task>.yaml (Table A.1), else
// the core default (pretrain::resolve_hyperparameters). The service runs on its own callback queue
// with two threads: a running pretraining never blocks the transition subscriber, and a second
// request gets its refusal at once. Progress (one message per epoch) on ~pretrain_progress.
// Parameters: config/pretrain.yaml.
#pragma once

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ntk_sac/PretrainCritic.h"
#include "ntk_sac/Transition.h"
#include "ntk_sac/pretrain/experience.h"
#include "ntk_sac/pretrain/pretrainer.h"

namespace ntk_sac::ros_nodes {

struct PretrainNodeParams {
  std::string output_dir;  ///< every checkpoint goes inside it; default $ROS_HOME/ntk_sac/pretrain
  std::vector<int> hidden{1024, 1024};
  std::string activation = "relu";
  std::string objective = "surrogate";
  std::string precision = "auto";
  int probe_n = 64;
  std::int64_t probe_seed = 0;    ///< probe sampled with it across the experience; < 0: the first
  int buffer_capacity = 1000000;  ///< transitions kept from `transition`
  std::string config_dir;         ///< task presets; empty: pretrain::config_directory()

  static PretrainNodeParams from_ros(const ros::NodeHandle& pnh);
};

/// `output` resolved against `output_dir` (relative paths are inside it); empty if the result
/// lies outside output_dir.
std::string resolve_output(const std::string& output_dir, const std::string& output);

class PretrainNode {
 public:
  PretrainNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~PretrainNode();

 private:
  bool on_pretrain(ntk_sac::PretrainCritic::Request& req, ntk_sac::PretrainCritic::Response& res);
  void on_transition(const ntk_sac::Transition::ConstPtr& msg);
  bool on_clear_buffer(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  /// Checks and builds the config and experience; returns an error message or "". Warnings of
  /// the bag reader (e.g. a truncated bag) or of the buffer's audit are appended to `warnings`.
  std::string prepare(const ntk_sac::PretrainCritic::Request& req, pretrain::PretrainConfig& config,
                      pretrain::Experience& experience, pretrain::PixelExperience& pixels,
                      pretrain::StepAudit& audit, std::string& heatmap,
                      std::vector<std::string>& warnings);

  ros::NodeHandle nh_, pnh_;
  PretrainNodeParams params_;
  ros::CallbackQueue service_queue_;
  std::unique_ptr<ros::AsyncSpinner> service_spinner_;
  ros::ServiceServer service_, clear_service_;
  ros::Subscriber transition_sub_;
  ros::Publisher progress_pub_;

  std::mutex buffer_mutex_;
  std::vector<pretrain::Transition> buffer_;
  bool buffer_full_warned_ = false;
  std::atomic<bool> busy_{false};
  std::atomic<bool> cancel_{false};
};

}  // namespace ntk_sac::ros_nodes
