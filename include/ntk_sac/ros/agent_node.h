// agent_node: SAC (sac/agent.h) trained online against sim_node through ROS.
//
// Lockstep: every observation that is not episode_over is answered with an ntk_sac/Action of the
// same (episode, step). The transition (s, a, r, s') is formed from two consecutive observations of
// an episode (the agent keeps s and a), so the agent needs only the `observation` topic. As
// pytorch_sac: the action at step t is chosen, then one update runs (t >= num_seed_steps), then
// the transition is stored; the action is published before the update, so the simulator steps
// while the agent learns. Evaluation: after the training episode in which the step count reaches a
// multiple of eval_every (and at the end), eval_episodes deterministic episodes (tanh(mu)), neither
// stored nor counted. Topics: episode_stats, train_stats; services: ~load_critic, ~save_checkpoint,
// ~start. SIGINT (and the end of training) saves a checkpoint. The critic the run starts from
// (its own random one, critic_init or the one ~load_critic loaded) is written to
// <out_dir>/critic_init.safetensors when the first observation is answered, so runs compared
// "with vs without pretraining" can be checked to share one initialisation. Parameters:
// config/agent.yaml.
#pragma once

#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "ntk_sac/Action.h"
#include "ntk_sac/LoadCritic.h"
#include "ntk_sac/Observation.h"
#include "ntk_sac/SaveCheckpoint.h"
#include "ntk_sac/TaskInfo.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/config.h"

namespace ntk_sac::ros_nodes {

struct AgentParams {
  int seed = 1;
  std::int64_t steps = 0;  ///< training steps; 0: unlimited
  std::int64_t eval_every = 10000;
  int eval_episodes = 10;
  std::string out_dir;                ///< checkpoints, eval.csv, train.csv; empty: no files
  std::string critic_init;            ///< pretrained critic to start from
  bool autostart = true;              ///< false: wait for ~start (or ~load_critic) before acting
  std::int64_t checkpoint_every = 0;  ///< 0: only at the end and on SIGINT
  bool checkpoint_replay = true;      ///< include the replay buffer in checkpoint.safetensors
  std::int64_t stats_every = 1000;
  int threads = 0;  ///< 0: sac::default_threads (2 for widths >= 256)
  bool shutdown_when_done = true;
  sac::SacConfig sac;

  static AgentParams from_ros(const ros::NodeHandle& pnh);
};

class AgentNode {
 public:
  AgentNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~AgentNode();  ///< saves a checkpoint if training ran (SIGINT path)

 private:
  void on_task_info(const ntk_sac::TaskInfo::ConstPtr& msg);
  void on_observation(const ntk_sac::Observation::ConstPtr& msg);
  bool on_load_critic(ntk_sac::LoadCritic::Request& req, ntk_sac::LoadCritic::Response& res);
  bool on_save_checkpoint(ntk_sac::SaveCheckpoint::Request& req,
                          ntk_sac::SaveCheckpoint::Response& res);
  bool on_start(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);

  void end_episode(const ntk_sac::Observation& last);
  void finish_training();
  std::string save_checkpoint(const std::string& directory);
  void publish_train_stats(const ros::Time& stamp);

  ros::NodeHandle nh_, pnh_;
  AgentParams params_;
  std::unique_ptr<sac::SacAgent> agent_;
  ntk_sac::TaskInfo info_;
  ros::Subscriber info_sub_, obs_sub_;
  ros::Publisher action_pub_, episode_pub_, train_pub_;
  ros::ServiceServer load_srv_, save_srv_, start_srv_;
  ros::ServiceClient reset_client_;

  bool started_ = false;
  bool done_ = false;
  bool saved_ = false;
  bool init_saved_ = false;  ///< critic_init.safetensors written
  std::int64_t step_ = 0;    ///< training environment steps
  std::int64_t updates_ = 0;
  std::int64_t next_eval_ = 0;
  int eval_left_ = 0;          ///< evaluation episodes still to run (the current one included)
  bool eval_episode_ = false;  ///< the current episode is an evaluation episode
  std::vector<double> eval_returns_;
  std::int64_t eval_step_ = 0;

  // The current episode as seen from the observations.
  bool have_episode_ = false;
  std::uint32_t episode_ = 0;
  std::int64_t answered_step_ = -1;  ///< step of the observation last answered
  double episode_return_ = 0;
  std::vector<float> last_obs_;
  ntk_sac::Action action_;

  sac::UpdateStats stat_sum_;
  int stat_count_ = 0;
  int actor_count_ = 0;
  ros::WallTime stats_wall_;
  std::int64_t stats_step_ = 0;
  std::ofstream eval_csv_, episodes_csv_;
};

}  // namespace ntk_sac::ros_nodes
