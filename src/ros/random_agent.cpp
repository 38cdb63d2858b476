#include "ntk_sac/ros/random_agent.h"

#include "ntk_sac/ros/params.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::ros_nodes {

RandomAgent::RandomAgent(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh) {
  const int seed = param(pnh_, "seed", 0);
  max_steps_ = param(pnh_, "max_steps", 0);
  report_every_ = param(pnh_, "report_every", report_every_);
  shutdown_when_done_ = param(pnh_, "shutdown_when_done", shutdown_when_done_);
  require(seed >= 0, pnh_, "seed", "must be >= 0");
  require(max_steps_ >= 0, pnh_, "max_steps", "must be >= 0");
  seed_ = static_cast<std::uint64_t>(seed);
  action_pub_ = nh_.advertise<ntk_sac::Action>("action", 10);
  info_sub_ = nh_.subscribe("task_info", 1, &RandomAgent::on_task_info, this);
  obs_sub_ = nh_.subscribe("observation", 10, &RandomAgent::on_observation, this,
                           ros::TransportHints().tcpNoDelay());
}

RandomAgent::~RandomAgent() {
  if (steps_ > 0) report("total");
}

void RandomAgent::on_task_info(const ntk_sac::TaskInfo::ConstPtr& msg) {
  action_dim_ = static_cast<int>(msg->action_dim);
}

void RandomAgent::report(const char* what) {
  const ros::WallTime now = ros::WallTime::now();
  const double total = (now - start_).toSec();
  ROS_INFO("random_agent: %s %lld steps, %lld episodes in %.2f s: %.0f lockstep steps/s", what,
           steps_, episodes_, total, total > 0 ? steps_ / total : 0.0);
  last_report_ = now;
  last_report_steps_ = steps_;
}

void RandomAgent::on_observation(const ntk_sac::Observation::ConstPtr& msg) {
  if (done_ || action_dim_ < 0) return;  // the latched task_info comes first on connection
  if (msg->episode_over) {
    ++episodes_;
    return;
  }
  if (steps_ == 0) start_ = last_report_ = ros::WallTime::now();
  action_.header.stamp = msg->header.stamp;
  action_.episode = msg->episode;
  action_.step = msg->step;
  action_.action.resize(action_dim_);
  // Per-episode generators, as `ntk_sac collect`: the same seed gives the same experience.
  if (msg->step == 0) rng_.seed(tasks::random_policy_seed(seed_, msg->episode));
  for (float& a : action_.action) a = uniform_(rng_);
  action_pub_.publish(action_);
  ++steps_;
  if (max_steps_ > 0 && steps_ >= max_steps_) {
    done_ = true;
    report("done:");
    if (shutdown_when_done_) ros::requestShutdown();
    return;
  }
  if (report_every_ > 0 && (steps_ & 255) == 0 &&
      (ros::WallTime::now() - last_report_).toSec() >= report_every_) {
    report("so far");
  }
}

}  // namespace ntk_sac::ros_nodes
