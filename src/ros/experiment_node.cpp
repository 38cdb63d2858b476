#include "ntk_sac/ros/experiment_node.h"

#include <ros/master.h>
#include <ros/network.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "ntk_sac/GetTaskInfo.h"
#include "ntk_sac/LoadCritic.h"
#include "ntk_sac/PretrainCritic.h"
#include "ntk_sac/pretrain/critic_io.h"
#include "ntk_sac/ros/params.h"
#include "ntk_sac/support/files.h"
#include "ntk_sac/tasks/task.h"

namespace fs = std::filesystem;

namespace ntk_sac::ros_nodes {

namespace {

// The last row of a run's log for the summary; "" (and a warning) if it cannot be read.
std::string last_line(const std::string& path) {
  try {
    return support::last_nonempty_line(support::read_regular_file(path));
  } catch (const support::FileError& e) {
    ROS_WARN_STREAM("experiment: " << e.what());
    return "";
  }
}

void write_metrics(std::ofstream& out, const char* name, const ntk_sac::NtkMetrics& m) {
  out << "  " << name << ": {n: " << m.n << ", mean_diagonal: " << m.mean_diagonal
      << ", mean_abs_offdiagonal: " << m.mean_abs_offdiagonal << ", ratio: " << m.ratio
      << ", condition_fraction: " << m.condition_fraction
      << ", effective_rank: " << m.effective_rank << "}\n";
}

// Asks the node `name` to shut down through its XML-RPC API, as `rosnode kill` does.
bool shutdown_node(const std::string& name, std::string& error) {
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = name;
  if (!ros::master::execute("lookupNode", args, result, payload, false)) {
    error = "the master does not know " + name;
    return false;
  }
  std::string host;
  std::uint32_t port = 0;
  if (!ros::network::splitURI(static_cast<std::string>(payload), host, port)) {
    error = "bad URI of " + name;
    return false;
  }
  XmlRpc::XmlRpcClient client(host.c_str(), static_cast<int>(port), "/");
  XmlRpc::XmlRpcValue request, response;
  request[0] = ros::this_node::getName();
  request[1] = std::string("experiment_node: the bag is complete");
  const bool ok = client.execute("shutdown", request, response);
  client.close();
  if (!ok) error = "the shutdown call to " + name + " failed";
  return ok;
}

// The newest closed bag <dir>/<prefix>*.bag written since `since` (rosbag record names them by
// their start time), "" while there is none or one is still .active.
std::string closed_bag(const std::string& dir, const std::string& prefix,
                       fs::file_time_type since) {
  std::string bag;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const auto written = fs::last_write_time(e.path(), ec);
    if (ec || written < since) continue;
    if (name.size() > 7 && name.compare(name.size() - 7, 7, ".active") == 0) return {};
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".bag") == 0 && e.path().string() > bag)
      bag = e.path().string();
  }
  return bag;
}

}  // namespace

std::string ExperimentNode::stop_recorder(const std::string& node, const std::string& dir,
                                          const std::string& prefix) {
  const std::string name = nh_.resolveName(node);
  std::string error;
  if (!shutdown_node(name, error)) {
    ROS_ERROR("experiment: cannot stop %s: %s", name.c_str(), error.c_str());
    return {};
  }
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(60);
  while (ros::ok() && !stop_ && ros::WallTime::now() < end) {
    const std::string bag = closed_bag(dir, prefix, started_);
    if (!bag.empty()) {
      ROS_INFO("experiment: %s stopped, %s closed", name.c_str(), bag.c_str());
      return bag;
    }
    ros::WallDuration(0.1).sleep();
  }
  ROS_ERROR("experiment: %s did not close a %s*.bag in %s", name.c_str(), prefix.c_str(),
            dir.c_str());
  return {};
}

std::string ExperimentNode::write_initial_critic() {
  const tasks::TaskSpec task = tasks::task_spec(param(pnh_, "task", std::string()));
  pretrain::CriticSpec spec;
  spec.obs_dim = task.obs_dim;
  spec.action_dim = task.action_dim;
  spec.hidden = int_list_param(pnh_, "hidden", spec.hidden);
  const std::string activation = param(pnh_, "activation", std::string());
  spec.activation = nn::parse_activation(activation.empty() ? "relu" : activation);
  auto critic =
      pretrain::make_critic<float>(spec, static_cast<std::uint64_t>(param(pnh_, "seed", 0)));
  critic.metadata["task"] = task.name;
  const std::string path = (fs::path(run_dir_) / "critic_init.safetensors").string();
  pretrain::save_critic(path, critic);
  ROS_INFO("experiment: initial critic (%s) -> %s", spec.describe().c_str(), path.c_str());
  return path;
}

ExperimentNode::ExperimentNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), started_(fs::file_time_type::clock::now() - std::chrono::seconds(5)) {
  run_dir_ = param(pnh_, "run_dir", std::string("/tmp/ntk_sac_experiment"));
  collect_ns_ = param(pnh_, "collect_ns", std::string("collect"));
  pretrain_service_ = param(pnh_, "pretrain_service", std::string("pretrain/pretrain_critic"));
  pretrained_ns_ = param(pnh_, "pretrained_ns", std::string("pretrained"));
  random_ns_ = param(pnh_, "random_ns", std::string("random"));
  timeout_ = param(pnh_, "timeout", 0.0);
  stop_recorders_ = param(pnh_, "stop_recorders", true);
  fs::create_directories(run_dir_);
  worker_ = std::thread([this] { run(); });
}

ExperimentNode::~ExperimentNode() {
  stop_ = true;
  if (worker_.joinable()) worker_.join();
}

bool ExperimentNode::wait_collection() {
  const std::string service = nh_.resolveName(collect_ns_ + "/get_task_info");
  if (!ros::service::waitForService(service, ros::Duration(60))) {
    ROS_ERROR("experiment: no %s", service.c_str());
    return false;
  }
  ros::WallTime last_log = ros::WallTime::now();
  while (ros::ok() && !stop_) {
    ntk_sac::GetTaskInfo info;
    if (ros::service::call(service, info) && info.response.done) {
      ROS_INFO("experiment: collection done: %u episodes, %llu steps", info.response.episodes_done,
               static_cast<unsigned long long>(info.response.total_steps));
      collected_steps_ = info.response.total_steps;
      return true;
    }
    if ((ros::WallTime::now() - last_log).toSec() > 10) {
      ROS_INFO("experiment: collecting, %u episodes so far", info.response.episodes_done);
      last_log = ros::WallTime::now();
    }
    ros::WallDuration(0.2).sleep();
  }
  return false;
}

bool ExperimentNode::wait_gone(const std::vector<std::string>& services) {
  const ros::WallTime start = ros::WallTime::now();
  while (ros::ok() && !stop_) {
    bool any = false;
    for (const auto& s : services) any |= ros::service::exists(s, false);
    if (!any) return true;
    if (timeout_ > 0 && (ros::WallTime::now() - start).toSec() > timeout_) {
      ROS_ERROR("experiment: training did not finish within %.0f s", timeout_);
      return false;
    }
    ros::WallDuration(0.5).sleep();
  }
  return false;
}

void ExperimentNode::run() {
  std::ofstream summary(fs::path(run_dir_) / "summary.yaml");
  const bool ok = run_steps(summary);
  if (ok) summary << "done: true\n" << std::flush;
  ROS_INFO("experiment: %s; summary in %s/summary.yaml", ok ? "done" : "FAILED", run_dir_.c_str());
  ros::requestShutdown();
}

bool ExperimentNode::run_steps(std::ofstream& summary) {
  if (!collect(summary)) return false;
  std::string critic_init;
  try {
    critic_init = write_initial_critic();
  } catch (const std::exception& e) {
    ROS_ERROR("experiment: cannot write the initial critic: %s", e.what());
    return false;
  }
  std::string pretrained;
  if (!pretrain(summary, critic_init, pretrained)) return false;
  return train(summary, pretrained, critic_init);
}

bool ExperimentNode::collect(std::ofstream& summary) {
  if (!wait_collection()) return false;
  ros::WallDuration(1.0).sleep();  // the last transitions reach the pretraining buffer and bag
  summary << "collect:\n  steps: " << collected_steps_ << "\n";
  if (stop_recorders_) {
    const std::string bag = stop_recorder(collect_ns_ + "/record", run_dir_, "experience");
    if (bag.empty()) return false;
    summary << "  bag: " << bag << "\n";
  }
  summary << std::flush;
  return true;
}

ntk_sac::PretrainCritic ExperimentNode::pretrain_request(const std::string& critic_init) {
  ntk_sac::PretrainCritic pretrain;
  auto& r = pretrain.request;
  r.task = param(pnh_, "task", std::string());
  r.a = param(pnh_, "a", 0.0);
  r.b = param(pnh_, "b", 0.0);
  r.mu = param(pnh_, "mu", 0.0);
  r.lr = param(pnh_, "lr", 0.0);
  r.epochs = static_cast<std::uint32_t>(param(pnh_, "epochs", 0));
  r.batch = static_cast<std::uint32_t>(param(pnh_, "batch", 0));
  r.num_u = static_cast<std::uint32_t>(param(pnh_, "num_u", 0));
  r.init_checkpoint = critic_init;  // its architecture is the critic's
  r.seed = static_cast<std::uint64_t>(param(pnh_, "seed", 0));
  r.output = (fs::path(run_dir_) / "pretrained_critic.safetensors").string();
  r.heatmap = (fs::path(run_dir_) / "ntk_before_after.png").string();
  return pretrain;
}

bool ExperimentNode::pretrain(std::ofstream& summary, const std::string& critic_init,
                              std::string& checkpoint) {
  ntk_sac::PretrainCritic pretrain = pretrain_request(critic_init);
  const std::string service = nh_.resolveName(pretrain_service_);
  if (!ros::service::waitForService(service, ros::Duration(60)) ||
      !ros::service::call(service, pretrain)) {
    ROS_ERROR("experiment: %s could not be called", service.c_str());
    return false;
  }
  const auto& p = pretrain.response;
  summary << "pretrain:\n  success: " << (p.success ? "true" : "false") << "\n  message: \""
          << p.message << "\"\n  init: " << critic_init << "\n  checkpoint: " << p.checkpoint
          << "\n  heatmap: " << p.heatmap << "\n  wall_time: " << p.wall_time
          << "\n  pairs: " << p.pairs << "\n  ntk_probe: \"" << p.probe << "\"\n";
  write_metrics(summary, "ntk_before", p.before);
  write_metrics(summary, "ntk_after", p.after);
  summary << std::flush;
  if (!p.success) {
    ROS_ERROR("experiment: pretraining failed: %s", p.message.c_str());
    return false;
  }
  ROS_INFO(
      "experiment: pretrained critic %s (NTK diagonal/off-diagonal ratio %.3g -> %.3g), "
      "heatmaps %s",
      p.checkpoint.c_str(), p.before.ratio, p.after.ratio, p.heatmap.c_str());
  checkpoint = p.checkpoint;
  return true;
}

bool ExperimentNode::train(std::ofstream& summary, const std::string& pretrained,
                           const std::string& critic_init) {
  // The two runs: the pretrained critic, and the same critic before pretraining.
  const std::string load_pre = nh_.resolveName(pretrained_ns_ + "/agent/load_critic");
  const std::string load_rnd = nh_.resolveName(random_ns_ + "/agent/load_critic");
  for (const auto& [srv, path] :
       {std::make_pair(load_pre, pretrained), std::make_pair(load_rnd, critic_init)}) {
    ntk_sac::LoadCritic load;
    load.request.path = path;
    if (!ros::service::waitForService(srv, ros::Duration(60)) || !ros::service::call(srv, load) ||
        !load.response.success) {
      ROS_ERROR("experiment: %s failed: %s", srv.c_str(), load.response.message.c_str());
      return false;
    }
  }
  ROS_INFO("experiment: training from the pretrained critic and from its initialisation");
  const ros::WallTime t0 = ros::WallTime::now();
  if (!wait_gone({load_pre, load_rnd})) return false;
  const double wall = (ros::WallTime::now() - t0).toSec();
  std::string pre_dir = param(pnh_, "pretrained_dir", std::string());
  std::string rnd_dir = param(pnh_, "random_dir", std::string());
  if (pre_dir.empty()) pre_dir = run_dir_ + "/sac_pretrained";
  if (rnd_dir.empty()) rnd_dir = run_dir_ + "/sac_random";
  summary << "train:\n  wall_time: " << wall << "\n  pretrained_critic_init: " << pretrained
          << "\n  random_critic_init: " << critic_init << "\n  pretrained_last_eval: \""
          << last_line(pre_dir + "/eval.csv") << "\"\n  random_last_eval: \""
          << last_line(rnd_dir + "/eval.csv") << "\"\n";
  if (stop_recorders_) {
    const std::string pre_bag = stop_recorder(pretrained_ns_ + "/record", pre_dir, "stats");
    const std::string rnd_bag = stop_recorder(random_ns_ + "/record", rnd_dir, "stats");
    summary << "  pretrained_bag: " << pre_bag << "\n  random_bag: " << rnd_bag << "\n";
  }
  return true;
}

}  // namespace ntk_sac::ros_nodes
