#include "ntk_sac/ros/agent_node.h"

#include <XmlRpcValue.h>

#include <algorithm>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "ntk_sac/EpisodeStats.h"
#include "ntk_sac/Reset.h"
#include "ntk_sac/TrainStats.h"
#include "ntk_sac/sac/critic.h"
#include "ntk_sac/sac/settings.h"

namespace ntk_sac::ros_nodes {
namespace {

// A parameter as the settings table's text: lists become comma lists.
std::string param_text(const XmlRpc::XmlRpcValue& v, const std::string& name) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return bool(const_cast<XmlRpc::XmlRpcValue&>(v)) ? "true" : "false";
    case XmlRpc::XmlRpcValue::TypeInt:
      return std::to_string(int(const_cast<XmlRpc::XmlRpcValue&>(v)));
    case XmlRpc::XmlRpcValue::TypeDouble: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g", double(const_cast<XmlRpc::XmlRpcValue&>(v)));
      return buf;
    }
    case XmlRpc::XmlRpcValue::TypeString:
      return std::string(const_cast<XmlRpc::XmlRpcValue&>(v));
    case XmlRpc::XmlRpcValue::TypeArray: {
      std::string text;
      for (int i = 0; i < v.size(); ++i)
        text += (i ? "," : "") + param_text(const_cast<XmlRpc::XmlRpcValue&>(v)[i], name);
      return text;
    }
    default:
      throw std::invalid_argument("parameter " + name + " is neither a value nor a list");
  }
}

}  // namespace

sac::TrainConfig train_config_from_ros(const ros::NodeHandle& pnh,
                                       const std::vector<std::string>& extra) {
  sac::TrainConfig config;
  std::set<std::string> known(extra.begin(), extra.end());
  for (const sac::Setting& s : sac::train_settings()) {
    if (s.name == "task" || s.name == "action_repeat") continue;  // the simulator's
    known.insert(s.name);
    XmlRpc::XmlRpcValue value;
    if (!pnh.getParam(s.name, value)) continue;
    try {
      s.set(config, param_text(value, pnh.resolveName(s.name)));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("parameter " + pnh.resolveName(s.name) + ": " + e.what());
    }
  }
  std::vector<std::string> names;
  ros::param::getParamNames(names);
  const std::string prefix = pnh.getNamespace() + "/";
  for (const std::string& name : names) {
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string key = name.substr(prefix.size());
    if (key.find('/') == std::string::npos && !known.count(key))
      ROS_WARN("agent_node: parameter %s is not a setting (ntk_sac settings lists them); ignored",
               name.c_str());
  }
  return config;
}

AgentNode::AgentNode(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh) {
  config_ = train_config_from_ros(pnh_, {"autostart", "shutdown_when_done"});
  pnh_.param("autostart", autostart_, autostart_);
  pnh_.param("shutdown_when_done", shutdown_when_done_, shutdown_when_done_);
  started_ = autostart_;
  action_pub_ = nh_.advertise<ntk_sac::Action>("action", 10);
  episode_pub_ = nh_.advertise<ntk_sac::EpisodeStats>("episode_stats", 100);
  train_pub_ = nh_.advertise<ntk_sac::TrainStats>("train_stats", 100);
  ntk_pub_ = nh_.advertise<ntk_sac::NtkStats>("ntk_stats", 100);
  load_srv_ = pnh_.advertiseService("load_critic", &AgentNode::on_load_critic, this);
  save_srv_ = pnh_.advertiseService("save_checkpoint", &AgentNode::on_save_checkpoint, this);
  start_srv_ = pnh_.advertiseService("start", &AgentNode::on_start, this);
  reset_client_ = nh_.serviceClient<ntk_sac::Reset>("reset", /*persistent=*/false);
  info_sub_ = nh_.subscribe("task_info", 1, &AgentNode::on_task_info, this);
  waiting_timer_ = nh_.createWallTimer(ros::WallDuration(5.0), &AgentNode::on_waiting, this);
}

AgentNode::~AgentNode() {
  if (!loop_ || loop_->done() || loop_->config().out.empty() || loop_->step() == 0) return;
  try {
    std::fprintf(stderr, "agent_node: shutting down at step %lld, checkpoint %s\n",
                 static_cast<long long>(loop_->step()), loop_->save_checkpoint().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "agent_node: checkpoint on shutdown failed: %s\n", e.what());
  }
}

void AgentNode::on_waiting(const ros::WallTimerEvent&) {
  if (loop_) {
    waiting_timer_.stop();
    return;
  }
  ROS_WARN("agent_node: waiting for the simulator's task on %s", info_sub_.getTopic().c_str());
}

void AgentNode::fail(const std::string& message) {
  ROS_FATAL("agent_node: %s", message.c_str());
  exit_code_ = 1;
  finished_ = true;
  ros::requestShutdown();
}

void AgentNode::on_task_info(const ntk_sac::TaskInfo::ConstPtr& msg) {
  if (loop_) {
    if (msg->task != loop_->shape().name || int(msg->obs_dim) != loop_->shape().obs_dim)
      ROS_ERROR("agent_node: the simulator's task changed (%s -> %s); ignoring",
                loop_->shape().name.c_str(), msg->task.c_str());
    return;
  }
  if (finished_) return;
  create_loop(*msg);
  if (!loop_) return;
  action_.action.resize(msg->action_dim);
  obs_sub_ = nh_.subscribe("observation", 10, &AgentNode::on_observation, this,
                           ros::TransportHints().tcpNoDelay());
  if (loop_->config().pixels) {
    const int size = loop_->config().pixel.image_size;
    frame_.resize(std::size_t(3 * size * size));
    image_sub_ = nh_.subscribe("camera/image_raw", 10, &AgentNode::on_image, this,
                               ros::TransportHints().tcpNoDelay());
  }
  ROS_INFO("agent_node: SAC on %s (obs %u, action %u), %s%s", msg->task.c_str(), msg->obs_dim,
           msg->action_dim, loop_->resumed() ? "resumed, " : "",
           started_ ? "training" : "waiting for ~start or ~load_critic");
  if (started_) handle(loop_->begin(), nullptr);
}

void AgentNode::create_loop(const ntk_sac::TaskInfo& info) {
  sac::TrainConfig config = config_;
  config.task = info.task;  // the simulator decides the task and its action repeat
  config.action_repeat = int(info.action_repeat);
  // A pixel run's frames are checked as they arrive (on_image).
  sac::TaskShape shape{info.task,
                       int(info.obs_dim),
                       int(info.action_dim),
                       int(info.episode_length),
                       int(info.action_repeat),
                       config.pixels ? config.pixel.image_size : 0};
  try {
    loop_ = std::make_unique<sac::TrainingLoop>(config, shape);
  } catch (const std::exception& e) {
    loop_.reset();
    fail(e.what());
    return;
  }
  loop_->on_episode = [this](const sac::EpisodeRecord& r) {
    ntk_sac::EpisodeStats m;
    m.header.stamp = answered_stamp_;
    m.task = loop_->shape().name;
    m.episode = std::uint32_t(r.episode);
    m.episode_return = r.episode_return;
    m.length = std::uint32_t(r.length);
    m.total_steps = std::uint64_t(r.step);
    m.eval = r.eval;
    episode_pub_.publish(m);
    ROS_INFO("agent_node: %s episode %lld, return %.1f, step %lld",
             r.eval ? "evaluation" : "training", static_cast<long long>(r.episode),
             r.episode_return, static_cast<long long>(r.step));
  };
  loop_->on_train_row = [this](const sac::TrainRecord& r) {
    ntk_sac::TrainStats m;
    m.header.stamp = answered_stamp_;
    m.step = std::uint64_t(r.step);
    m.updates = std::uint64_t(r.updates);
    m.critic_loss = r.critic_loss;
    m.actor_loss = r.actor_loss;
    m.alpha_loss = r.alpha_loss;
    m.alpha = r.alpha;
    m.mean_q = r.mean_q;
    m.entropy = r.entropy;
    m.steps_per_second = r.steps_per_second;
    train_pub_.publish(m);
  };
  loop_->on_ntk = [this](const sac::NtkRecord& r) {
    ntk_sac::NtkStats m;
    m.header.stamp = answered_stamp_;
    m.step = std::uint64_t(r.step);
    m.updates = std::uint64_t(r.updates);
    m.metrics.n = std::uint32_t(r.metrics.n);
    m.metrics.mean_diagonal = r.metrics.mean_diagonal;
    m.metrics.mean_abs_offdiagonal = r.metrics.mean_abs_off_diagonal;
    m.metrics.ratio = r.metrics.ratio;
    m.metrics.condition_fraction = r.metrics.condition7_fraction;
    m.metrics.effective_rank = r.metrics.effective_rank;
    m.td_interference = r.td_interference;
    m.td_interference_ratio = r.td_interference_ratio;
    ntk_pub_.publish(m);
  };
  loop_->on_eval = [](const sac::EvalRecord& r) {
    ROS_INFO("agent_node: step %lld, eval return %.1f over %zu episodes",
             static_cast<long long>(r.step), r.mean(), r.returns.size());
  };
}

void AgentNode::handle(sac::TrainingLoop::Request request, const ntk_sac::Observation* answered) {
  switch (request) {
    case sac::TrainingLoop::Request::kAct:
      action_.header.stamp = answered->header.stamp;
      action_.episode = answered->episode;
      action_.step = answered->step;
      std::copy(loop_->action(), loop_->action() + action_.action.size(), action_.action.begin());
      action_pub_.publish(action_);  // the simulator steps while we update
      answered_any_ = true;
      answered_step_ = answered->step;
      answered_stamp_ = answered->header.stamp;
      loop_->learn();
      return;
    case sac::TrainingLoop::Request::kReset:
      reset_simulator();
      return;
    case sac::TrainingLoop::Request::kDone:
      finished_ = true;
      ROS_INFO("agent_node: training done at step %lld%s%s", static_cast<long long>(loop_->step()),
               loop_->config().out.empty() ? "" : ", run directory ", loop_->config().out.c_str());
      if (shutdown_when_done_) ros::requestShutdown();
      return;
  }
}

void AgentNode::reset_simulator() {
  ntk_sac::Reset reset;
  reset.request.use_episode = true;
  reset.request.episode = std::uint32_t(loop_->episode());
  reset.request.use_seed = true;
  reset.request.seed = loop_->episode_seed();
  while (ros::ok() && !reset_client_.waitForExistence(ros::Duration(5.0)))
    ROS_WARN("agent_node: waiting for the simulator's %s service",
             reset_client_.getService().c_str());
  if (!reset_client_.call(reset) || !reset.response.success) {
    fail("could not reset the simulator into episode " + std::to_string(loop_->episode()) + ": " +
         reset.response.message);
    return;
  }
  episode_ = reset.request.episode;
  episode_stamp_ = reset.response.observation.header.stamp;
  answered_any_ = false;
  waiting_.reset();
}

void AgentNode::on_observation(const ntk_sac::Observation::ConstPtr& msg) {
  if (!loop_ || !started_ || finished_) return;
  const ntk_sac::Observation& o = *msg;
  // Only the episode the loop started, from its reset on.
  if (o.episode != episode_ || o.header.stamp < episode_stamp_) return;
  if (answered_any_ && o.step == answered_step_ && o.header.stamp == answered_stamp_) {
    action_pub_.publish(action_);  // the simulator resent it: our action may have been lost
    return;
  }
  const bool next = answered_any_ ? o.step == answered_step_ + 1 : o.step == 0;
  if (!next) {
    ROS_WARN_THROTTLE(1.0,
                      "agent_node: episode %u step %u out of order (last answered %u); "
                      "ignored",
                      o.episode, o.step, answered_step_);
    return;
  }
  if (int(o.observation.size()) != loop_->shape().obs_dim) {
    fail("observation of size " + std::to_string(o.observation.size()) + ", expected " +
         std::to_string(loop_->shape().obs_dim));
    return;
  }
  if (!loop_->config().pixels) {
    answer(o, nullptr);
    return;
  }
  for (const auto& image : images_)
    if (image->header.stamp == o.header.stamp) {
      answer(o, image.get());
      return;
    }
  waiting_ = msg;  // its frame is still on the way
}

void AgentNode::on_image(const sensor_msgs::Image::ConstPtr& msg) {
  if (!loop_ || finished_) return;
  const int size = loop_->config().pixel.image_size;
  if (int(msg->width) != size || int(msg->height) != size || msg->encoding != "rgb8" ||
      msg->step != msg->width * 3 || msg->data.size() != std::size_t(msg->step) * msg->height) {
    fail(image_sub_.getTopic() + ": a " + std::to_string(msg->width) + "x" +
         std::to_string(msg->height) + " " + msg->encoding + " frame (step " +
         std::to_string(msg->step) + ", " + std::to_string(msg->data.size()) +
         " bytes); the pixel agent needs " + std::to_string(size) + "x" + std::to_string(size) +
         " rgb8 (image_size; sim_node's image_width and image_height)");
    return;
  }
  images_.push_back(msg);
  if (images_.size() > 8) images_.pop_front();  // a resent observation finds its frame here
  if (waiting_ && waiting_->header.stamp == msg->header.stamp) {
    const auto o = waiting_;
    waiting_.reset();
    answer(*o, msg.get());
  }
}

void AgentNode::answer(const ntk_sac::Observation& o, const sensor_msgs::Image* image) {
  if (image) {  // rows of RGB pixels to channels first
    const std::size_t pixels = std::size_t(image->width) * image->height;
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t i = 0; i < pixels; ++i) frame_[c * pixels + i] = image->data[i * 3 + c];
  }
  sac::EnvStep s;
  s.observation = o.observation.data();
  s.frame = image ? frame_.data() : nullptr;
  s.reward = o.reward;
  s.first = !answered_any_;
  s.terminal = o.terminal;
  s.unstable = o.unstable;
  s.episode_over = o.episode_over;
  try {
    handle(loop_->on_step(s), &o);
  } catch (const std::exception& e) {
    fail(e.what());
  }
}

bool AgentNode::on_load_critic(ntk_sac::LoadCritic::Request& req,
                               ntk_sac::LoadCritic::Response& res) {
  res.success = false;
  if (!loop_) {
    res.message = "no task yet (waiting for the simulator's task_info)";
  } else if (loop_->step() > 0 || loop_->resumed()) {
    res.message =
        "training has started (step " + std::to_string(loop_->step()) + "): load a critic before";
  } else {
    try {
      loop_->set_initial_critic(req.path);
      res.success = true;
      res.message = "critic loaded from " + req.path;
    } catch (const std::exception& e) {
      res.message = e.what();
    }
  }
  if (res.success) {
    ROS_INFO("agent_node: %s", res.message.c_str());
    if (!started_) {
      started_ = true;
      handle(loop_->begin(), nullptr);
    }
  } else {
    ROS_WARN("agent_node: load_critic refused: %s", res.message.c_str());
  }
  return true;
}

bool AgentNode::on_save_checkpoint(ntk_sac::SaveCheckpoint::Request& req,
                                   ntk_sac::SaveCheckpoint::Response& res) {
  res.success = false;
  if (!loop_) {
    res.message = "no agent yet (waiting for the simulator's task_info)";
  } else if (!req.directory.empty()) {
    res.message = "checkpoints go into the run directory (out); leave directory empty";
  } else if (loop_->config().out.empty()) {
    res.message = "no run directory: set the parameter out";
  } else {
    try {
      res.message =
          "saved " + loop_->save_checkpoint() + " at step " + std::to_string(loop_->step());
      res.directory = loop_->config().out;
      res.success = true;
    } catch (const std::exception& e) {
      res.message = e.what();
    }
  }
  return true;
}

bool AgentNode::on_start(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  res.success = true;
  if (started_) {
    res.message = "already training";
    return true;
  }
  started_ = true;
  res.message = loop_ ? "training" : "training as soon as the task is known";
  if (loop_) handle(loop_->begin(), nullptr);
  return true;
}

}  // namespace ntk_sac::ros_nodes
