#include "ntk_sac/ros/experiment_node.h"

#include <std_srvs/Trigger.h>

#include <filesystem>
#include <fstream>

#include "ntk_sac/GetTaskInfo.h"
#include "ntk_sac/LoadCritic.h"
#include "ntk_sac/PretrainCritic.h"
#include "ntk_sac/ros/params.h"

namespace fs = std::filesystem;

namespace ntk_sac::ros_nodes {

namespace {

std::string last_line(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

void write_metrics(std::ofstream& out, const char* name, const ntk_sac::NtkMetrics& m) {
  out << "  " << name << ": {n: " << m.n << ", mean_diagonal: " << m.mean_diagonal
      << ", mean_abs_offdiagonal: " << m.mean_abs_offdiagonal << ", ratio: " << m.ratio
      << ", condition_fraction: " << m.condition_fraction
      << ", effective_rank: " << m.effective_rank << "}\n";
}

}  // namespace

ExperimentNode::ExperimentNode(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh) {
  run_dir_ = param(pnh_, "run_dir", std::string("/tmp/ntk_sac_experiment"));
  collect_ns_ = param(pnh_, "collect_ns", std::string("collect"));
  pretrain_service_ = param(pnh_, "pretrain_service", std::string("pretrain/pretrain_critic"));
  pretrained_ns_ = param(pnh_, "pretrained_ns", std::string("pretrained"));
  random_ns_ = param(pnh_, "random_ns", std::string("random"));
  timeout_ = param(pnh_, "timeout", 0.0);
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
  std::ofstream summary;
  bool ok = false;
  const auto finish = [&] {
    ROS_INFO("experiment: %s; summary in %s/summary.yaml", ok ? "done" : "FAILED",
             run_dir_.c_str());
    ros::requestShutdown();
  };
  summary.open(fs::path(run_dir_) / "summary.yaml");
  if (!wait_collection()) return finish();
  ros::WallDuration(1.0).sleep();  // the last transitions reach the pretraining buffer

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
  for (int h : int_list_param(pnh_, "hidden", {}))
    r.hidden.push_back(static_cast<std::uint32_t>(h));
  r.activation = param(pnh_, "activation", std::string());
  r.seed = static_cast<std::uint64_t>(param(pnh_, "seed", 0));
  r.output = (fs::path(run_dir_) / "pretrained_critic.safetensors").string();
  const std::string service = nh_.resolveName(pretrain_service_);
  if (!ros::service::waitForService(service, ros::Duration(60)) ||
      !ros::service::call(service, pretrain)) {
    ROS_ERROR("experiment: %s could not be called", service.c_str());
    return finish();
  }
  const auto& p = pretrain.response;
  summary << "pretrain:\n  success: " << (p.success ? "true" : "false") << "\n  message: \""
          << p.message << "\"\n  checkpoint: " << p.checkpoint << "\n  wall_time: " << p.wall_time
          << "\n";
  write_metrics(summary, "ntk_before", p.before);
  write_metrics(summary, "ntk_after", p.after);
  summary << std::flush;
  if (!p.success) {
    ROS_ERROR("experiment: pretraining failed: %s", p.message.c_str());
    return finish();
  }
  ROS_INFO("experiment: pretrained critic %s (NTK diagonal/off-diagonal ratio %.3g -> %.3g)",
           p.checkpoint.c_str(), p.before.ratio, p.after.ratio);

  const std::string load = nh_.resolveName(pretrained_ns_ + "/agent/load_critic");
  const std::string start = nh_.resolveName(random_ns_ + "/agent/start");
  ntk_sac::LoadCritic load_srv;
  load_srv.request.path = p.checkpoint;
  std_srvs::Trigger start_srv;
  if (!ros::service::waitForService(load, ros::Duration(60)) ||
      !ros::service::call(load, load_srv) || !load_srv.response.success) {
    ROS_ERROR("experiment: %s failed: %s", load.c_str(), load_srv.response.message.c_str());
    return finish();
  }
  if (!ros::service::waitForService(start, ros::Duration(60)) ||
      !ros::service::call(start, start_srv)) {
    ROS_ERROR("experiment: %s failed", start.c_str());
    return finish();
  }
  ROS_INFO("experiment: training from the pretrained and from a random critic");
  const ros::WallTime t0 = ros::WallTime::now();
  if (!wait_gone({load, start})) return finish();
  const double wall = (ros::WallTime::now() - t0).toSec();
  const std::string pre_dir = param(pnh_, "pretrained_dir", run_dir_ + "/sac_pretrained");
  const std::string rnd_dir = param(pnh_, "random_dir", run_dir_ + "/sac_random");
  summary << "train:\n  wall_time: " << wall << "\n  pretrained_last_eval: \""
          << last_line(pre_dir + "/eval.csv") << "\"\n  random_last_eval: \""
          << last_line(rnd_dir + "/eval.csv") << "\"\n"
          << std::flush;
  ok = true;
  finish();
}

}  // namespace ntk_sac::ros_nodes
