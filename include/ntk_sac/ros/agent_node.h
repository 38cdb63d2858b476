// agent_node: the SAC training loop (sac/training_loop.h, the one `ntk_sac train` runs) driven by
// sim_node's topics. With the same settings, task and seed it writes the same run directory as
// `ntk_sac train` (config.yaml, eval.csv, train.csv, episodes.csv, checkpoints), and resumes from
// it after SIGINT as the tool does.
//
// Lockstep: every observation that is not episode_over is answered with an ntk_sac/Action of the
// same (episode, step); the action is published before the SAC update, so the simulator steps
// while the agent learns. Episodes: the loop starts every episode, training or evaluation, through
// sim_node's `reset` service (use_episode and use_seed: the loop's seeded sequence), and answers
// only observations stamped at or after that reset. A resent observation (same episode, step and
// stamp) gets the same action again.
//
// Parameters: every training setting under its name (sac/settings.h, config/agent.yaml; task and
// action_repeat default to the simulator's), plus autostart and shutdown_when_done. Topics:
// episode_stats, train_stats, ntk_stats (the loop's records); services: ~load_critic,
// ~save_checkpoint, ~start. A checkpoint is saved at the end, every checkpoint_every steps and on
// SIGINT. A fatal error (a critic of the wrong architecture, a run directory of other settings)
// ends the node with exit code 1.
//
// Pixels (the `pixels` setting): the agent also subscribes to sim_node's camera/image_raw and
// answers an observation once the frame of the same stamp has arrived (sim_node renders each step
// before it publishes the observation; either may arrive first). The loop sees the frame (rgb8,
// image_size square, turned channels first) and stacks frames itself; a frame of another size or
// encoding ends the node with exit code 1, naming both sizes.
#pragma once

#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Trigger.h>

#include <cstdint>
#include <deque>
#include <memory>
#include <string>

#include "ntk_sac/Action.h"
#include "ntk_sac/LoadCritic.h"
#include "ntk_sac/NtkStats.h"
#include "ntk_sac/Observation.h"
#include "ntk_sac/SaveCheckpoint.h"
#include "ntk_sac/TaskInfo.h"
#include "ntk_sac/sac/config.h"
#include "ntk_sac/sac/training_loop.h"

namespace ntk_sac::ros_nodes {

/// The training settings from `pnh`'s parameters (each setting under its name), defaults for
/// those not set; warns about private parameters that are neither settings nor in `extra`.
sac::TrainConfig train_config_from_ros(const ros::NodeHandle& pnh,
                                       const std::vector<std::string>& extra = {});

class AgentNode {
 public:
  AgentNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~AgentNode();  ///< saves a checkpoint if training ran and is not done (the SIGINT path)

  int exit_code() const { return exit_code_; }

 private:
  void on_task_info(const ntk_sac::TaskInfo::ConstPtr& msg);
  void on_observation(const ntk_sac::Observation::ConstPtr& msg);
  void on_image(const sensor_msgs::Image::ConstPtr& msg);
  /// Steps the loop with observation `o` (and, in a pixel run, its frame).
  void answer(const ntk_sac::Observation& o, const sensor_msgs::Image* image);
  bool on_load_critic(ntk_sac::LoadCritic::Request& req, ntk_sac::LoadCritic::Response& res);
  bool on_save_checkpoint(ntk_sac::SaveCheckpoint::Request& req,
                          ntk_sac::SaveCheckpoint::Response& res);
  bool on_start(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  void on_waiting(const ros::WallTimerEvent&);

  void create_loop(const ntk_sac::TaskInfo& info);
  void handle(sac::TrainingLoop::Request request, const ntk_sac::Observation* answered);
  void reset_simulator();
  void fail(const std::string& message);

  ros::NodeHandle nh_, pnh_;
  sac::TrainConfig config_;
  bool autostart_ = true, shutdown_when_done_ = true;
  std::unique_ptr<sac::TrainingLoop> loop_;
  ros::Subscriber info_sub_, obs_sub_, image_sub_;
  ros::Publisher action_pub_, episode_pub_, train_pub_, ntk_pub_;
  ros::ServiceServer load_srv_, save_srv_, start_srv_;
  ros::ServiceClient reset_client_;
  ros::WallTimer waiting_timer_;

  bool started_ = false;
  bool finished_ = false;
  int exit_code_ = 0;
  // The episode the loop is in, as the simulator numbers it, and the observation last answered.
  std::uint32_t episode_ = 0;
  ros::Time episode_stamp_;  ///< stamp of the reset that started it: older messages are stale
  bool answered_any_ = false;
  std::uint32_t answered_step_ = 0;
  ros::Time answered_stamp_;
  ntk_sac::Action action_;
  // Pixel runs: the latest frames, and an observation waiting for its frame.
  std::deque<sensor_msgs::Image::ConstPtr> images_;
  ntk_sac::Observation::ConstPtr waiting_;
  std::vector<std::uint8_t> frame_;  ///< channels first
};

}  // namespace ntk_sac::ros_nodes
