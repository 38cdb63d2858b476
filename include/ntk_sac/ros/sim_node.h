// sim_node: a task of the core library (tasks/task.h) as a ROS simulator.
//
// Lockstep by default: after every reset and step it publishes an ntk_sac/Observation and waits for
// the ntk_sac/Action of that (episode, step); each valid action advances exactly one agent step, as
// fast as the agent answers. Nothing here waits on ROS time (timers are wall timers), so a node
// using /use_sim_time can drive it without deadlock. With `lockstep: false` it runs free at
// `realtime_factor`, holding the last action.
//
// Topics (relative to the node's namespace): observation, transition, task_info (latched),
// camera/image_raw and camera/camera_info (image_transport's names), /clock, /tf; subscribes to
// action. Services: reset, get_task_info. Parameters: config/sim.yaml.
//
// The camera: images carry the tf frame `<frame_prefix><camera>_optical_frame`, published on /tf
// with the bodies as a child of the camera's MuJoCo body (world_frame for the world body) in
// REP 103's optical convention (z forward, x right, y down; MuJoCo's cameras look along -z with
// y up). camera_info holds the pinhole intrinsics of MuJoCo's rendering: square pixels,
// fx = fy = (height / 2) / tan(fovy / 2) (fovy is vertical), the principal point at the image
// centre, no distortion. A new subscriber of observation, /tf, the image or camera_info gets the
// current one at once, so an idle lockstep simulator can be inspected.
#pragma once

#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ntk_sac/Action.h"
#include "ntk_sac/GetTaskInfo.h"
#include "ntk_sac/Observation.h"
#include "ntk_sac/Reset.h"
#include "ntk_sac/TaskInfo.h"
#include "ntk_sac/Transition.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::ros_nodes {

/// Parameters of sim_node (private `~` parameters; config/sim.yaml documents each).
/// Limits of SimParams (config/sim.yaml documents them).
constexpr double kMinRealtimeFactor = 1e-3, kMaxRealtimeFactor = 1e3;
constexpr int kMaxImageSide = 4096;

struct SimParams {
  std::string task = "cartpole_swingup";
  int seed = 0;
  int action_repeat = 1;
  bool lockstep = true;
  double realtime_factor = 1.0;
  std::string world_frame = "world";
  std::string frame_prefix;  ///< prepended to body frame names (one per instance in a namespace)
  bool publish_tf = true;
  int tf_every = 1;  ///< publish tf every N agent steps (and after every reset)
  bool publish_clock = true;
  bool render = false;  ///< render every step even without subscribers
  int image_width = 84;
  int image_height = 84;
  int max_episodes = 0;    ///< 0: unlimited; otherwise stop after that many episodes
  bool auto_reset = true;  ///< false: after an episode, wait for a `reset` call (agent_node's way)
  bool shutdown_when_done = true;
  int wait_for_subscribers = 0;  ///< transition subscribers required before the first observation
  double resend_period = 1.0;  ///< wall seconds without an action before the observation is resent
  double max_rate = 0;         ///< lockstep: at most this many steps per wall second (0: unlimited)

  /// Reads every parameter from `pnh` (defaults as above); throws std::invalid_argument on a bad
  /// one.
  static SimParams from_ros(const ros::NodeHandle& pnh);
};

class SimNode {
 public:
  /// Creates the task and the ROS interface; throws on a bad parameter or an unknown task.
  SimNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~SimNode();

  const SimParams& params() const { return params_; }

 private:
  void on_action(const ntk_sac::Action::ConstPtr& msg);
  bool on_reset(ntk_sac::Reset::Request& req, ntk_sac::Reset::Response& res);
  bool on_get_task_info(ntk_sac::GetTaskInfo::Request& req, ntk_sac::GetTaskInfo::Response& res);
  void on_resend(const ros::WallTimerEvent& event);
  void on_free_run(const ros::WallTimerEvent& event);

  /// Checks an action; returns an empty string if it can be applied, else the reason.
  std::string check_action(const ntk_sac::Action& msg, bool check_step) const;
  void step(const std::vector<float>& action);
  /// Starts episode `episode` from `seed`, or from its seed in the seeded sequence.
  void reset_episode(std::uint32_t episode, std::optional<std::uint64_t> seed);
  void start_if_ready();
  void publish_observation();
  void emit_rate_limited();
  void publish_clock();
  void publish_tf();
  tf2_msgs::TFMessage make_tf() const;
  void publish_image();
  /// Renders the current state; false if rendering failed (images are then disabled).
  bool make_image(sensor_msgs::Image& image);
  sensor_msgs::CameraInfo make_camera_info() const;
  ntk_sac::TaskInfo make_task_info() const;
  ros::Time sim_stamp() const;

  ros::NodeHandle nh_, pnh_;
  SimParams params_;
  std::unique_ptr<tasks::Task> task_;
  std::vector<std::string> body_frames_;
  std::string camera_parent_frame_, camera_frame_;

  ros::Publisher observation_pub_, transition_pub_, task_info_pub_, image_pub_, camera_info_pub_,
      clock_pub_, tf_pub_;
  ros::Subscriber action_sub_;
  ros::ServiceServer reset_srv_, info_srv_;
  ros::WallTimer resend_timer_, free_run_timer_, rate_timer_;
  ros::WallTime last_emit_;

  ntk_sac::Observation obs_;  ///< the observation last published (the current state)
  ntk_sac::Transition transition_;
  Eigen::VectorXf action_;          ///< reused action buffer
  std::vector<float> held_action_;  ///< free-running mode: the last valid action
  double sim_time_ = 0;  ///< seconds of simulation time since start (monotonic over resets)
  std::uint32_t episode_ = 0;
  std::uint64_t total_steps_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t clipped_ = 0;
  int episodes_done_ = 0;
  bool started_ = false;
  bool done_ = false;
  bool render_failed_ = false;
  ros::WallTime last_activity_;
};

}  // namespace ntk_sac::ros_nodes
