#include "ntk_sac/ros/sim_node.h"

#include <geometry_msgs/TransformStamped.h>
#include <rosgraph_msgs/Clock.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ntk_sac/ros/params.h"

namespace ntk_sac::ros_nodes {

SimParams SimParams::from_ros(const ros::NodeHandle& pnh) {
  SimParams p;
  p.task = param(pnh, "task", p.task);
  p.seed = param(pnh, "seed", p.seed);
  p.action_repeat = param(pnh, "action_repeat", p.action_repeat);
  p.lockstep = param(pnh, "lockstep", p.lockstep);
  p.realtime_factor = param(pnh, "realtime_factor", p.realtime_factor);
  p.world_frame = param(pnh, "world_frame", p.world_frame);
  p.frame_prefix = param(pnh, "frame_prefix", p.frame_prefix);
  p.publish_tf = param(pnh, "publish_tf", p.publish_tf);
  p.tf_every = param(pnh, "tf_every", p.tf_every);
  p.publish_clock = param(pnh, "publish_clock", p.publish_clock);
  p.render = param(pnh, "render", p.render);
  p.image_width = param(pnh, "image_width", p.image_width);
  p.image_height = param(pnh, "image_height", p.image_height);
  p.max_episodes = param(pnh, "max_episodes", p.max_episodes);
  p.auto_reset = param(pnh, "auto_reset", p.auto_reset);
  p.shutdown_when_done = param(pnh, "shutdown_when_done", p.shutdown_when_done);
  p.wait_for_subscribers = param(pnh, "wait_for_subscribers", p.wait_for_subscribers);
  p.resend_period = param(pnh, "resend_period", p.resend_period);
  p.max_rate = param(pnh, "max_rate", p.max_rate);
  require(p.seed >= 0, pnh, "seed", "must be >= 0");
  require(p.action_repeat >= 1, pnh, "action_repeat", "must be >= 1");
  // Bounds keep every wall-clock period a ROS duration can hold, and images what a frame buffer
  // can.
  require_range(p.realtime_factor, kMinRealtimeFactor, kMaxRealtimeFactor, pnh, "realtime_factor");
  require(p.tf_every >= 1, pnh, "tf_every", "must be >= 1");
  require_range(p.image_width, 1, kMaxImageSide, pnh, "image_width");
  require_range(p.image_height, 1, kMaxImageSide, pnh, "image_height");
  require(p.max_episodes >= 0, pnh, "max_episodes", "must be >= 0");
  require(p.wait_for_subscribers >= 0, pnh, "wait_for_subscribers", "must be >= 0");
  require_range(p.resend_period, 1e-3, 3600, pnh, "resend_period");
  if (p.max_rate != 0) require_range(p.max_rate, 1e-3, 1e6, pnh, "max_rate");
  require(!p.world_frame.empty(), pnh, "world_frame", "must not be empty");
  return p;
}

SimNode::SimNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), params_(SimParams::from_ros(pnh)) {
  tasks::TaskOptions options;
  options.action_repeat = params_.action_repeat;
  task_ = tasks::make_task(params_.task, options);
  const mjModel* model = task_->model();
  for (int b = 1; b < model->nbody; ++b) {
    const char* name = mj_id2name(model, mjOBJ_BODY, b);
    body_frames_.push_back(params_.frame_prefix + (name != nullptr && name[0] != '\0'
                                                       ? std::string(name)
                                                       : "body" + std::to_string(b)));
  }
  if (task_->camera_id() < 0)
    throw std::invalid_argument("sim_node: task " + params_.task + " has no camera");
  const int cam_body = model->cam_bodyid[task_->camera_id()];
  camera_parent_frame_ = cam_body == 0 ? params_.world_frame : body_frames_[cam_body - 1];
  camera_frame_ = params_.frame_prefix + task_->spec().camera + "_optical_frame";
  action_.resize(task_->action_dim());
  held_action_.assign(task_->action_dim(), 0.0f);

  // Latched description; streams unlatched. Observation subscribers are told the current state.
  task_info_pub_ = nh_.advertise<ntk_sac::TaskInfo>("task_info", 1, /*latch=*/true);
  observation_pub_ = nh_.advertise<ntk_sac::Observation>(
      "observation", 10, [this](const ros::SingleSubscriberPublisher&) {
        if (started_ && !done_ && params_.lockstep) publish_observation();
      });
  transition_pub_ = nh_.advertise<ntk_sac::Transition>("transition", 1000);
  image_pub_ = nh_.advertise<sensor_msgs::Image>("camera/image_raw", 2,
                                                 [this](const ros::SingleSubscriberPublisher& sub) {
                                                   sensor_msgs::Image image;
                                                   if (started_ && !done_ && make_image(image))
                                                     sub.publish(image);
                                                 });
  camera_info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>(
      "camera/camera_info", 2, [this](const ros::SingleSubscriberPublisher& sub) {
        if (started_ && !done_) sub.publish(make_camera_info());
      });
  if (params_.publish_clock) clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  if (params_.publish_tf) {
    tf_pub_ = nh_.advertise<tf2_msgs::TFMessage>("/tf", 100,
                                                 [this](const ros::SingleSubscriberPublisher& sub) {
                                                   if (started_ && !done_) sub.publish(make_tf());
                                                 });
  }
  action_sub_ =
      nh_.subscribe("action", 10, &SimNode::on_action, this, ros::TransportHints().tcpNoDelay());
  reset_srv_ = nh_.advertiseService("reset", &SimNode::on_reset, this);
  info_srv_ = nh_.advertiseService("get_task_info", &SimNode::on_get_task_info, this);

  task_info_pub_.publish(make_task_info());
  obs_.task = params_.task;
  obs_.header.frame_id = params_.world_frame;
  transition_.task = params_.task;
  transition_.header.frame_id = params_.world_frame;
  task_->reset(tasks::episode_seed(static_cast<std::uint64_t>(params_.seed), 0));
  episode_ = 0;
  obs_.episode = 0;
  obs_.step = 0;
  obs_.reward = 0;
  obs_.terminal = obs_.truncated = obs_.unstable = obs_.episode_over = false;
  obs_.observation.assign(task_->observation().data(),
                          task_->observation().data() + task_->obs_dim());
  sim_time_ = task_->spec().control_timestep * params_.action_repeat;  // never stamp with time 0
  last_activity_ = ros::WallTime::now();

  const double check = std::min(params_.resend_period, 0.05);
  resend_timer_ = nh_.createWallTimer(ros::WallDuration(check), &SimNode::on_resend, this);
  rate_timer_ = nh_.createWallTimer(
      ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { publish_observation(); },
      /*oneshot=*/true,
      /*autostart=*/false);
  if (!params_.lockstep) {
    const double period =
        task_->spec().control_timestep * params_.action_repeat / params_.realtime_factor;
    free_run_timer_ = nh_.createWallTimer(ros::WallDuration(period), &SimNode::on_free_run, this,
                                          /*oneshot=*/false, /*autostart=*/false);
  }
  ROS_INFO("sim_node: task %s (obs %d, action %d, %d agent steps per episode), seed %d, %s",
           params_.task.c_str(), task_->obs_dim(), task_->action_dim(), task_->episode_length(),
           params_.seed, params_.lockstep ? "lockstep" : "free running");
}

SimNode::~SimNode() {
  ROS_INFO("sim_node: %llu steps, %u episodes, %llu actions rejected, %llu clipped",
           static_cast<unsigned long long>(total_steps_), episode_,
           static_cast<unsigned long long>(rejected_), static_cast<unsigned long long>(clipped_));
}

ros::Time SimNode::sim_stamp() const { return ros::Time(sim_time_); }

ntk_sac::TaskInfo SimNode::make_task_info() const {
  const tasks::TaskSpec& spec = task_->spec();
  ntk_sac::TaskInfo info;
  info.task = spec.name;
  info.obs_dim = spec.obs_dim;
  info.action_dim = spec.action_dim;
  info.action_low.assign(spec.action_dim, -1.0f);
  info.action_high.assign(spec.action_dim, 1.0f);
  const mjModel* model = task_->model();
  for (int a = 0; a < model->nu; ++a) {
    const char* name = mj_id2name(model, mjOBJ_ACTUATOR, a);
    info.actuator_names.push_back(name != nullptr ? name : "actuator" + std::to_string(a));
  }
  info.control_timestep = spec.control_timestep;
  info.physics_substeps = spec.physics_substeps;
  info.action_repeat = params_.action_repeat;
  info.step_duration = spec.control_timestep * params_.action_repeat;
  info.episode_length = task_->episode_length();
  info.world_frame = params_.world_frame;
  info.body_frames = body_frames_;
  info.camera = spec.camera;
  info.camera_frame = camera_frame_;
  info.image_width = params_.image_width;
  info.image_height = params_.image_height;
  info.seed = params_.seed;
  info.lockstep = params_.lockstep;
  info.realtime_factor = params_.realtime_factor;
  return info;
}

std::string SimNode::check_action(const ntk_sac::Action& msg, bool check_step) const {
  if (static_cast<int>(msg.action.size()) != task_->action_dim()) {
    return "action of length " + std::to_string(msg.action.size()) + ", the task needs " +
           std::to_string(task_->action_dim());
  }
  for (float v : msg.action) {
    if (!std::isfinite(v)) return "action with a non-finite value";
  }
  if (check_step) {
    if (!started_) return "action before the first observation";
    if (done_) return "action after the last episode";
    if (obs_.episode_over) return "action for a finished episode";
    if (msg.episode != obs_.episode || msg.step != obs_.step) {
      return "stale action for episode " + std::to_string(msg.episode) + " step " +
             std::to_string(msg.step) + ", the current one is episode " +
             std::to_string(obs_.episode) + " step " + std::to_string(obs_.step);
    }
  }
  return {};
}

void SimNode::on_action(const ntk_sac::Action::ConstPtr& msg) {
  const std::string problem = check_action(*msg, params_.lockstep);
  if (!problem.empty()) {
    ++rejected_;
    ROS_WARN_THROTTLE(1.0,
                      "sim_node: rejected %s (%llu rejected so far); the simulation did not step",
                      problem.c_str(), static_cast<unsigned long long>(rejected_));
    return;
  }
  if (params_.lockstep) {
    step(msg->action);
  } else {
    held_action_ = msg->action;
  }
}

void SimNode::step(const std::vector<float>& action) {
  bool clipped = false;
  for (int i = 0; i < task_->action_dim(); ++i) {
    const float v = action[i];
    clipped |= v < -1.0f || v > 1.0f;
    action_[i] = std::clamp(v, -1.0f, 1.0f);
  }
  if (clipped) ++clipped_;
  const bool want_transition = transition_pub_.getNumSubscribers() > 0;
  if (want_transition) {
    transition_.episode = obs_.episode;
    transition_.step = obs_.step;
    transition_.observation = obs_.observation;
    transition_.action.assign(action_.data(), action_.data() + action_.size());
  }
  tasks::StepResult result;
  try {
    result = task_->step(action_);
  } catch (const std::exception& e) {
    ROS_ERROR("sim_node: step failed (%s); resetting", e.what());
    result.unstable = true;
  }
  ++total_steps_;
  last_activity_ = ros::WallTime::now();
  sim_time_ += task_->spec().control_timestep * params_.action_repeat;
  const Eigen::VectorXf& o = task_->observation();
  obs_.observation.assign(o.data(), o.data() + o.size());
  obs_.step += 1;
  obs_.reward = result.reward;
  obs_.terminal = result.terminal;
  obs_.truncated = result.truncated;
  obs_.unstable = result.unstable;
  obs_.episode_over = result.episode_over();
  obs_.header.stamp = sim_stamp();
  publish_clock();
  if (obs_.episode_over || obs_.step % params_.tf_every == 0) publish_tf();
  publish_image();
  if (want_transition && !result.unstable) {
    transition_.header.stamp = obs_.header.stamp;
    transition_.reward = result.reward;
    transition_.next_observation = obs_.observation;
    transition_.terminal = result.terminal;
    transition_.truncated = result.truncated;
    transition_pub_.publish(transition_);
  }
  if (result.unstable)
    ROS_WARN("sim_node: episode %u became unstable at step %u", obs_.episode, obs_.step);
  if (obs_.episode_over || params_.max_rate <= 0) {
    publish_observation();
  } else {
    emit_rate_limited();
  }
  if (obs_.episode_over) {
    ++episodes_done_;
    if (params_.max_episodes > 0 && episodes_done_ >= params_.max_episodes) {
      done_ = true;
      free_run_timer_.stop();
      ROS_INFO("sim_node: %d episodes done (%llu steps)", episodes_done_,
               static_cast<unsigned long long>(total_steps_));
      if (params_.shutdown_when_done) {
        // Leave subscribers (rosbag record) a moment to receive the last messages.
        resend_timer_ = nh_.createWallTimer(
            ros::WallDuration(1.0), [](const ros::WallTimerEvent&) { ros::requestShutdown(); },
            true);
      }
      return;
    }
    if (params_.auto_reset) reset_episode(episode_ + 1, std::nullopt);
  }
}

void SimNode::reset_episode(std::uint32_t episode, std::optional<std::uint64_t> seed) {
  episode_ = episode;
  task_->reset(seed ? *seed
                    : tasks::episode_seed(static_cast<std::uint64_t>(params_.seed), episode));
  sim_time_ += task_->spec().control_timestep * params_.action_repeat;  // time never goes back
  const Eigen::VectorXf& o = task_->observation();
  obs_.observation.assign(o.data(), o.data() + o.size());
  obs_.episode = episode_;
  obs_.step = 0;
  obs_.reward = 0;
  obs_.terminal = obs_.truncated = obs_.unstable = obs_.episode_over = false;
  obs_.header.stamp = sim_stamp();
  last_activity_ = ros::WallTime::now();
  if (!started_) return;
  publish_clock();
  publish_tf();
  publish_image();
  publish_observation();
}

void SimNode::start_if_ready() {
  if (started_) return;
  if (static_cast<int>(transition_pub_.getNumSubscribers()) < params_.wait_for_subscribers) {
    ROS_INFO_THROTTLE(5.0, "sim_node: waiting for %d subscriber(s) of %s",
                      params_.wait_for_subscribers, transition_pub_.getTopic().c_str());
    return;
  }
  started_ = true;
  obs_.header.stamp = sim_stamp();
  publish_clock();
  publish_tf();
  publish_image();
  publish_observation();
  if (!params_.lockstep) free_run_timer_.start();
}

void SimNode::on_resend(const ros::WallTimerEvent&) {
  if (done_) return;
  if (!started_) {
    start_if_ready();
    return;
  }
  // Lockstep: a lost observation or action must not stall the loop forever.
  if (params_.lockstep &&
      (ros::WallTime::now() - last_activity_).toSec() >= params_.resend_period &&
      observation_pub_.getNumSubscribers() > 0) {
    last_activity_ = ros::WallTime::now();
    publish_image();  // a pixel agent answers only once it also has the observation's frame
    publish_observation();
  }
}

void SimNode::on_free_run(const ros::WallTimerEvent&) {
  if (!started_ || done_) return;
  step(held_action_);
}

bool SimNode::on_reset(ntk_sac::Reset::Request& req, ntk_sac::Reset::Response& res) {
  if (done_) {
    res.success = false;
    res.message = "the last episode is done";
    return true;
  }
  reset_episode(req.use_episode ? req.episode : episode_ + 1,
                req.use_seed ? std::optional<std::uint64_t>(req.seed) : std::nullopt);
  res.success = true;
  res.message = "episode " + std::to_string(episode_) +
                (req.use_seed ? " seed " + std::to_string(req.seed) : "");
  res.observation = obs_;
  return true;
}

bool SimNode::on_get_task_info(ntk_sac::GetTaskInfo::Request&,
                               ntk_sac::GetTaskInfo::Response& res) {
  res.info = make_task_info();
  res.total_steps = total_steps_;
  res.episode = obs_.episode;
  res.step = obs_.step;
  res.rejected_actions = rejected_;
  res.clipped_actions = clipped_;
  res.episodes_done = static_cast<std::uint32_t>(episodes_done_);
  res.done = done_;
  return true;
}

void SimNode::publish_observation() { observation_pub_.publish(obs_); }

void SimNode::emit_rate_limited() {
  // Lockstep with max_rate: the next observation is released no earlier than 1/max_rate after the
  // previous one, by a one-shot wall timer (the callback thread never sleeps).
  const ros::WallTime now = ros::WallTime::now();
  const ros::WallTime due = last_emit_ + ros::WallDuration(1.0 / params_.max_rate);
  if (now >= due) {
    last_emit_ = now;
    publish_observation();
    return;
  }
  last_emit_ = due;
  rate_timer_.stop();
  rate_timer_.setPeriod(due - now);
  rate_timer_.start();
}

void SimNode::publish_clock() {
  if (!params_.publish_clock) return;
  rosgraph_msgs::Clock clock;
  clock.clock = sim_stamp();
  clock_pub_.publish(clock);
}

void SimNode::publish_tf() {
  if (!params_.publish_tf || tf_pub_.getNumSubscribers() == 0) return;
  tf_pub_.publish(make_tf());
}

tf2_msgs::TFMessage SimNode::make_tf() const {
  const mjModel* model = task_->model();
  const mjData* data = task_->data();
  tf2_msgs::TFMessage msg;
  msg.transforms.resize(body_frames_.size() + 1);
  const ros::Time stamp = sim_stamp();
  for (std::size_t i = 0; i < body_frames_.size(); ++i) {
    const int b = static_cast<int>(i) + 1;
    geometry_msgs::TransformStamped& t = msg.transforms[i];
    t.header.stamp = stamp;
    t.header.frame_id = params_.world_frame;
    t.child_frame_id = body_frames_[i];
    t.transform.translation.x = data->xpos[3 * b + 0];
    t.transform.translation.y = data->xpos[3 * b + 1];
    t.transform.translation.z = data->xpos[3 * b + 2];
    // MuJoCo quaternions are (w, x, y, z); geometry_msgs are (x, y, z, w).
    t.transform.rotation.w = data->xquat[4 * b + 0];
    t.transform.rotation.x = data->xquat[4 * b + 1];
    t.transform.rotation.y = data->xquat[4 * b + 2];
    t.transform.rotation.z = data->xquat[4 * b + 3];
  }
  // The camera's optical frame in its body's frame: R = R_body^T R_cam diag(1, -1, -1) (MuJoCo's
  // camera axes x right, y up, looking along -z, turned to z forward, y down), from the poses of
  // this step (a tracking camera moves relative to its body).
  const int cam = task_->camera_id();
  const int body = model->cam_bodyid[cam];
  using Matrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
  const Eigen::Map<const Matrix3> body_rotation(data->xmat + 9 * body);
  const Eigen::Map<const Matrix3> cam_rotation(data->cam_xmat + 9 * cam);
  const Eigen::Map<const Eigen::Vector3d> body_position(data->xpos + 3 * body);
  const Eigen::Map<const Eigen::Vector3d> cam_position(data->cam_xpos + 3 * cam);
  const Eigen::Vector3d position = body_rotation.transpose() * (cam_position - body_position);
  const Eigen::Matrix3d optical =
      body_rotation.transpose() * cam_rotation * Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Eigen::Quaterniond rotation(optical);
  geometry_msgs::TransformStamped& t = msg.transforms.back();
  t.header.stamp = stamp;
  t.header.frame_id = camera_parent_frame_;
  t.child_frame_id = camera_frame_;
  t.transform.translation.x = position.x();
  t.transform.translation.y = position.y();
  t.transform.translation.z = position.z();
  t.transform.rotation.x = rotation.x();
  t.transform.rotation.y = rotation.y();
  t.transform.rotation.z = rotation.z();
  t.transform.rotation.w = rotation.w();
  return msg;
}

void SimNode::publish_image() {
  if (!params_.render && image_pub_.getNumSubscribers() == 0 &&
      camera_info_pub_.getNumSubscribers() == 0)
    return;
  sensor_msgs::Image image;
  if (make_image(image)) image_pub_.publish(image);
  camera_info_pub_.publish(make_camera_info());
}

bool SimNode::make_image(sensor_msgs::Image& image) {
  if (render_failed_) return false;
  try {
    const tasks::Image& frame = task_->render(params_.image_width, params_.image_height);
    image.header.stamp = sim_stamp();
    image.header.frame_id = camera_frame_;
    image.width = frame.width;
    image.height = frame.height;
    image.encoding = "rgb8";
    image.is_bigendian = 0;
    image.step = frame.width * 3;
    image.data = frame.rgb;
    return true;
  } catch (const std::exception& e) {
    render_failed_ = true;
    ROS_ERROR("sim_node: rendering failed, images disabled: %s", e.what());
    return false;
  }
}

sensor_msgs::CameraInfo SimNode::make_camera_info() const {
  const double fovy = task_->model()->cam_fovy[task_->camera_id()] * M_PI / 180.0;
  const double f = 0.5 * params_.image_height / std::tan(0.5 * fovy);
  // Pixel centres at integer coordinates (ROS, OpenCV): the image centre is at (w - 1) / 2.
  const double cx = 0.5 * (params_.image_width - 1), cy = 0.5 * (params_.image_height - 1);
  sensor_msgs::CameraInfo info;
  info.header.stamp = sim_stamp();
  info.header.frame_id = camera_frame_;
  info.width = static_cast<std::uint32_t>(params_.image_width);
  info.height = static_cast<std::uint32_t>(params_.image_height);
  info.distortion_model = "plumb_bob";
  info.D.assign(5, 0.0);
  info.K = {f, 0, cx, 0, f, cy, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {f, 0, cx, 0, 0, f, cy, 0, 0, 0, 1, 0};
  return info;
}

}  // namespace ntk_sac::ros_nodes
