#include "ntk_sac/ros/agent_node.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include "ntk_sac/EpisodeStats.h"
#include "ntk_sac/Reset.h"
#include "ntk_sac/TrainStats.h"
#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/ros/params.h"
#include "ntk_sac/sac/critic.h"

namespace fs = std::filesystem;

namespace ntk_sac::ros_nodes {

AgentParams AgentParams::from_ros(const ros::NodeHandle& pnh) {
  AgentParams p;
  p.seed = param(pnh, "seed", p.seed);
  p.steps = param(pnh, "steps", static_cast<int>(p.steps));
  p.eval_every = param(pnh, "eval_every", static_cast<int>(p.eval_every));
  p.eval_episodes = param(pnh, "eval_episodes", p.eval_episodes);
  p.out_dir = param(pnh, "out_dir", p.out_dir);
  p.critic_init = param(pnh, "critic_init", p.critic_init);
  p.autostart = param(pnh, "autostart", p.autostart);
  p.checkpoint_every = param(pnh, "checkpoint_every", static_cast<int>(p.checkpoint_every));
  p.checkpoint_replay = param(pnh, "checkpoint_replay", p.checkpoint_replay);
  p.stats_every = param(pnh, "stats_every", static_cast<int>(p.stats_every));
  p.threads = param(pnh, "threads", p.threads);
  p.shutdown_when_done = param(pnh, "shutdown_when_done", p.shutdown_when_done);
  sac::SacConfig& s = p.sac;
  s.hidden = int_list_param(pnh, "hidden", s.hidden);
  s.activation = nn::parse_activation(param(pnh, "activation", nn::to_string(s.activation)));
  s.batch_size = param(pnh, "batch_size", s.batch_size);
  s.discount = param(pnh, "discount", s.discount);
  s.init_temperature = param(pnh, "init_temperature", s.init_temperature);
  s.learnable_temperature = param(pnh, "learnable_temperature", s.learnable_temperature);
  s.actor_lr = param(pnh, "actor_lr", s.actor_lr);
  s.critic_lr = param(pnh, "critic_lr", s.critic_lr);
  s.alpha_lr = param(pnh, "alpha_lr", s.alpha_lr);
  s.critic_tau = param(pnh, "critic_tau", s.critic_tau);
  s.actor_update_frequency = param(pnh, "actor_update_frequency", s.actor_update_frequency);
  s.critic_target_update_frequency =
      param(pnh, "critic_target_update_frequency", s.critic_target_update_frequency);
  s.replay_capacity = param(pnh, "replay_capacity", static_cast<int>(s.replay_capacity));
  s.num_seed_steps = param(pnh, "num_seed_steps", static_cast<int>(s.num_seed_steps));
  s.parallel_critics = param(pnh, "parallel_critics", s.parallel_critics);
  s.validate();
  require(p.seed >= 0, pnh, "seed", "must be >= 0");
  require(p.steps >= 0, pnh, "steps", "must be >= 0");
  require(p.eval_every > 0, pnh, "eval_every", "must be > 0");
  require(p.eval_episodes >= 0, pnh, "eval_episodes", "must be >= 0");
  require(p.checkpoint_every >= 0, pnh, "checkpoint_every", "must be >= 0");
  require(p.stats_every >= 0, pnh, "stats_every", "must be >= 0");
  require(p.threads >= 0, pnh, "threads", "must be >= 0");
  return p;
}

AgentNode::AgentNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), params_(AgentParams::from_ros(pnh)) {
  if (!params_.out_dir.empty()) {
    fs::create_directories(params_.out_dir);
    eval_csv_.open(fs::path(params_.out_dir) / "eval.csv");
    episodes_csv_.open(fs::path(params_.out_dir) / "episodes.csv");
    if (!eval_csv_ || !episodes_csv_)
      throw std::invalid_argument("cannot write into out_dir " + params_.out_dir);
    std::string header = "step,mean_return";
    for (int e = 1; e <= params_.eval_episodes; ++e) header += ",return_" + std::to_string(e);
    eval_csv_ << header << "\n" << std::flush;
    episodes_csv_ << "episode,step,return,length,eval,wall_seconds\n" << std::flush;
  }
  if (!params_.critic_init.empty() && !fs::is_regular_file(params_.critic_init)) {
    throw std::invalid_argument("critic_init " + params_.critic_init + " is not a file");
  }
  nn::set_num_threads(params_.threads > 0 ? params_.threads : sac::default_threads(params_.sac));
  next_eval_ = params_.eval_every;
  started_ = params_.autostart;
  action_pub_ = nh_.advertise<ntk_sac::Action>("action", 10);
  episode_pub_ = nh_.advertise<ntk_sac::EpisodeStats>("episode_stats", 100);
  train_pub_ = nh_.advertise<ntk_sac::TrainStats>("train_stats", 100);
  load_srv_ = pnh_.advertiseService("load_critic", &AgentNode::on_load_critic, this);
  save_srv_ = pnh_.advertiseService("save_checkpoint", &AgentNode::on_save_checkpoint, this);
  start_srv_ = pnh_.advertiseService("start", &AgentNode::on_start, this);
  reset_client_ = nh_.serviceClient<ntk_sac::Reset>("reset", /*persistent=*/false);
  info_sub_ = nh_.subscribe("task_info", 1, &AgentNode::on_task_info, this);
  stats_wall_ = ros::WallTime::now();
}

AgentNode::~AgentNode() {
  if (agent_ && !saved_ && step_ > 0 && !params_.out_dir.empty()) {
    try {
      std::fprintf(stderr, "agent_node: shutting down at step %lld, checkpoint %s\n",
                   static_cast<long long>(step_), save_checkpoint(params_.out_dir).c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "agent_node: checkpoint on shutdown failed: %s\n", e.what());
    }
  }
}

void AgentNode::on_task_info(const ntk_sac::TaskInfo::ConstPtr& msg) {
  if (agent_) {
    if (msg->obs_dim != info_.obs_dim || msg->action_dim != info_.action_dim) {
      ROS_ERROR("agent_node: the simulator's task changed (%s -> %s); ignoring", info_.task.c_str(),
                msg->task.c_str());
    }
    return;
  }
  info_ = *msg;
  try {
    agent_ = std::make_unique<sac::SacAgent>(msg->obs_dim, msg->action_dim, params_.sac,
                                             static_cast<std::uint64_t>(params_.seed),
                                             msg->episode_length);
    if (!params_.critic_init.empty()) {
      sac::check_critic_file(params_.critic_init, agent_->critic_spec());
      agent_->set_critic(sac::load_critic(params_.critic_init));
      ROS_INFO("agent_node: critic from %s", params_.critic_init.c_str());
    }
  } catch (const std::exception& e) {
    ROS_FATAL("agent_node: %s", e.what());
    agent_.reset();
    ros::requestShutdown();
    return;
  }
  action_.action.resize(msg->action_dim);
  obs_sub_ = nh_.subscribe("observation", 10, &AgentNode::on_observation, this,
                           ros::TransportHints().tcpNoDelay());
  ROS_INFO("agent_node: SAC on %s (obs %u, action %u), %s", msg->task.c_str(), msg->obs_dim,
           msg->action_dim, started_ ? "training" : "waiting for ~start or ~load_critic");
}

void AgentNode::on_observation(const ntk_sac::Observation::ConstPtr& msg) {
  if (!agent_ || !started_ || done_) return;
  if (!init_saved_ && !params_.out_dir.empty()) {
    // The critic this run starts from, before any update (see the header).
    init_saved_ = true;
    const std::string path = (fs::path(params_.out_dir) / "critic_init.safetensors").string();
    try {
      sac::save_critic(path, agent_->critic(), {{"task", info_.task}, {"step", "0"}});
    } catch (const std::exception& e) {
      ROS_ERROR("agent_node: cannot write %s: %s", path.c_str(), e.what());
    }
  }
  const ntk_sac::Observation& o = *msg;
  if (o.observation.size() != info_.obs_dim) {
    ROS_WARN_THROTTLE(1.0, "agent_node: observation of size %zu, expected %u", o.observation.size(),
                      info_.obs_dim);
    return;
  }
  if (!have_episode_ || o.episode != episode_) {
    if (have_episode_ && o.episode < episode_) return;  // late message of an old episode
    have_episode_ = true;
    episode_ = o.episode;
    answered_step_ = -1;
    episode_return_ = 0;
    eval_episode_ = eval_left_ > 0;
  }
  const std::int64_t step = o.step;
  if (answered_step_ == std::numeric_limits<std::int64_t>::max()) return;  // episode already over
  if (step == answered_step_) {  // the simulator resent it: our action may have been lost
    action_pub_.publish(action_);
    return;
  }
  if (step < answered_step_) return;
  if (answered_step_ >= 0) {
    if (step == answered_step_ + 1) {
      episode_return_ += o.reward;
      if (!eval_episode_ && !o.unstable) {
        agent_->observe(last_obs_.data(), action_.action.data(), static_cast<float>(o.reward),
                        o.observation.data(), o.terminal);
      }
    } else {
      ROS_WARN("agent_node: episode %u jumped from step %lld to %lld; transition dropped",
               o.episode, static_cast<long long>(answered_step_), static_cast<long long>(step));
    }
  }
  if (o.episode_over) {
    answered_step_ = std::numeric_limits<std::int64_t>::max();
    end_episode(o);
    return;
  }
  const bool training_over = params_.steps > 0 && step_ >= params_.steps;
  if (training_over && !eval_episode_) {
    // The budget ended mid-episode: cut it and evaluate (or finish).
    answered_step_ = std::numeric_limits<std::int64_t>::max();
    end_episode(o);
    if (!done_) {
      ntk_sac::Reset reset;
      if (!reset_client_.call(reset) || !reset.response.success) {
        ROS_ERROR("agent_node: could not reset the simulator for the final evaluation");
        finish_training();
      }
    }
    return;
  }
  action_.header.stamp = o.header.stamp;
  action_.episode = o.episode;
  action_.step = o.step;
  if (eval_episode_) {
    agent_->act(o.observation.data(), true, action_.action.data());
  } else {
    agent_->explore(o.observation.data(), step_, action_.action.data());
  }
  action_pub_.publish(action_);  // the simulator steps while we update
  answered_step_ = step;
  last_obs_ = o.observation;
  if (eval_episode_) return;
  sac::UpdateStats s;
  if (agent_->update(step_, &s)) {
    ++updates_;
    stat_sum_.critic_loss += s.critic_loss;
    stat_sum_.mean_q += s.mean_q;
    stat_sum_.alpha += s.alpha;
    ++stat_count_;
    if (s.actor_updated) {
      stat_sum_.actor_loss += s.actor_loss;
      stat_sum_.alpha_loss += s.alpha_loss;
      stat_sum_.entropy += s.entropy;
      ++actor_count_;
    }
  }
  ++step_;
  if (params_.stats_every > 0 && step_ % params_.stats_every == 0)
    publish_train_stats(o.header.stamp);
  if (params_.checkpoint_every > 0 && step_ % params_.checkpoint_every == 0 &&
      !params_.out_dir.empty()) {
    save_checkpoint(params_.out_dir);
  }
}

void AgentNode::end_episode(const ntk_sac::Observation& last) {
  const std::uint32_t length = last.step;
  ntk_sac::EpisodeStats stats;
  stats.header.stamp = last.header.stamp;
  stats.task = info_.task;
  stats.episode = last.episode;
  stats.episode_return = episode_return_;
  stats.length = length;
  stats.total_steps = static_cast<std::uint64_t>(step_);
  stats.eval = eval_episode_;
  episode_pub_.publish(stats);
  if (episodes_csv_.is_open()) {
    char row[160];
    std::snprintf(row, sizeof row, "%u,%lld,%.4f,%u,%d,%.3f\n", last.episode,
                  static_cast<long long>(step_), episode_return_, length, eval_episode_ ? 1 : 0,
                  (ros::WallTime::now() - stats_wall_).toSec());
    episodes_csv_ << row << std::flush;
  }
  const bool training_over = params_.steps > 0 && step_ >= params_.steps;
  if (eval_episode_) {
    eval_returns_.push_back(episode_return_);
    if (--eval_left_ == 0) {
      double mean = 0;
      for (double r : eval_returns_) mean += r / static_cast<double>(eval_returns_.size());
      ROS_INFO("agent_node: step %lld, eval return %.1f over %zu episodes",
               static_cast<long long>(eval_step_), mean, eval_returns_.size());
      if (eval_csv_.is_open()) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%lld,%.4f", static_cast<long long>(eval_step_), mean);
        eval_csv_ << buf;
        for (double r : eval_returns_) {
          std::snprintf(buf, sizeof buf, ",%.4f", r);
          eval_csv_ << buf;
        }
        eval_csv_ << "\n" << std::flush;
      }
      eval_returns_.clear();
      if (training_over) finish_training();
    }
  } else {
    ROS_INFO("agent_node: episode %u, return %.1f, step %lld", last.episode, episode_return_,
             static_cast<long long>(step_));
    if (params_.eval_episodes > 0 && (step_ >= next_eval_ || training_over)) {
      eval_left_ = params_.eval_episodes;
      eval_step_ = step_;
      while (next_eval_ <= step_) next_eval_ += params_.eval_every;
    } else if (training_over) {
      finish_training();
    }
  }
}

void AgentNode::finish_training() {
  done_ = true;
  if (!params_.out_dir.empty()) {
    ROS_INFO("agent_node: training done at step %lld, checkpoint %s", static_cast<long long>(step_),
             save_checkpoint(params_.out_dir).c_str());
  }
  if (params_.shutdown_when_done) ros::requestShutdown();
}

std::string AgentNode::save_checkpoint(const std::string& directory) {
  fs::create_directories(directory);
  nn::SafeTensors st;
  agent_->save(st, params_.checkpoint_replay);
  st.metadata["ros.step"] = std::to_string(step_);
  st.metadata["ros.updates"] = std::to_string(updates_);
  st.metadata["task"] = info_.task;
  const std::string path = (fs::path(directory) / "checkpoint.safetensors").string();
  nn::save_safetensors(path, st);
  sac::save_critic((fs::path(directory) / "critic.safetensors").string(), agent_->critic(),
                   {{"task", info_.task}, {"step", std::to_string(step_)}});
  saved_ = true;
  return path;
}

void AgentNode::publish_train_stats(const ros::Time& stamp) {
  ntk_sac::TrainStats m;
  m.header.stamp = stamp;
  m.step = static_cast<std::uint64_t>(step_);
  m.updates = static_cast<std::uint64_t>(updates_);
  if (stat_count_ > 0) {
    m.critic_loss = stat_sum_.critic_loss / stat_count_;
    m.mean_q = stat_sum_.mean_q / stat_count_;
    m.alpha = stat_sum_.alpha / stat_count_;
  } else {
    m.alpha = agent_->alpha();
  }
  if (actor_count_ > 0) {
    m.actor_loss = stat_sum_.actor_loss / actor_count_;
    m.alpha_loss = stat_sum_.alpha_loss / actor_count_;
    m.entropy = stat_sum_.entropy / actor_count_;
  }
  const ros::WallTime now = ros::WallTime::now();
  const double dt = (now - stats_wall_).toSec();
  m.steps_per_second = dt > 0 ? static_cast<double>(step_ - stats_step_) / dt : 0.0;
  stats_wall_ = now;
  stats_step_ = step_;
  stat_sum_ = sac::UpdateStats();
  stat_count_ = actor_count_ = 0;
  train_pub_.publish(m);
}

bool AgentNode::on_load_critic(ntk_sac::LoadCritic::Request& req,
                               ntk_sac::LoadCritic::Response& res) {
  res.success = false;
  if (!agent_) {
    res.message = "no task yet (waiting for the simulator's task_info)";
  } else if (updates_ > 0) {
    res.message =
        "training has started (" + std::to_string(updates_) + " updates): load a critic before";
  } else {
    try {
      sac::check_critic_file(req.path, agent_->critic_spec());
      agent_->set_critic(sac::load_critic(req.path));
      res.success = true;
      res.message = "critic loaded from " + req.path;
      started_ = true;
    } catch (const std::exception& e) {
      res.message = e.what();
    }
  }
  if (res.success) {
    ROS_INFO("agent_node: %s", res.message.c_str());
  } else {
    ROS_WARN("agent_node: load_critic refused: %s", res.message.c_str());
  }
  return true;
}

bool AgentNode::on_save_checkpoint(ntk_sac::SaveCheckpoint::Request& req,
                                   ntk_sac::SaveCheckpoint::Response& res) {
  res.success = false;
  const std::string dir = req.directory.empty() ? params_.out_dir : req.directory;
  if (!agent_) {
    res.message = "no agent yet (waiting for the simulator's task_info)";
  } else if (dir.empty()) {
    res.message = "no directory given and no out_dir set";
  } else {
    try {
      res.message = "saved " + save_checkpoint(dir) + " at step " + std::to_string(step_);
      res.directory = fs::absolute(dir).string();
      res.success = true;
    } catch (const std::exception& e) {
      res.message = e.what();
    }
  }
  return true;
}

bool AgentNode::on_start(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  started_ = true;
  res.success = true;
  res.message = agent_ ? "training" : "training as soon as the task is known";
  return true;
}

}  // namespace ntk_sac::ros_nodes
