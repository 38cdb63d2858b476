#include "ntk_sac/ros/pretrain_node.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "ntk_sac/PretrainProgress.h"
#include "ntk_sac/bag/transition_bag.h"
#include "ntk_sac/pretrain/critic_io.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/pretrain/pixel_critic.h"
#include "ntk_sac/ros/params.h"
#include "ntk_sac/tasks/image.h"

namespace fs = std::filesystem;

namespace ntk_sac::ros_nodes {

namespace {

std::string default_output_dir() {
  const char* home = std::getenv("ROS_HOME");
  if (home != nullptr && home[0] != '\0') return (fs::path(home) / "ntk_sac" / "pretrain").string();
  const char* user = std::getenv("HOME");
  return (fs::path(user != nullptr ? user : "/tmp") / ".ros" / "ntk_sac" / "pretrain").string();
}

ntk_sac::NtkMetrics to_msg(const pretrain::NtkMetrics& m) {
  ntk_sac::NtkMetrics msg;
  msg.n = m.n;
  msg.mean_diagonal = m.mean_diagonal;
  msg.mean_abs_offdiagonal = m.mean_abs_off_diagonal;
  msg.ratio = m.ratio;
  msg.condition_fraction = m.condition7_fraction;
  msg.effective_rank = m.effective_rank;
  return msg;
}

const char* const kGivenFields[] = {"a", "b", "mu", "lr", "epochs", "batch", "num_u"};

// A numeric field is explicit when it is non-zero or named in `given` (so 0 can be asked for).
pretrain::ExplicitHyperparameters explicit_hyperparameters(
    const ntk_sac::PretrainCritic::Request& req) {
  auto named = [&](const char* field) {
    return std::find(req.given.begin(), req.given.end(), field) != req.given.end();
  };
  pretrain::ExplicitHyperparameters e;
  if (req.a != 0 || named("a")) e.a = req.a;
  if (req.b != 0 || named("b")) e.b = req.b;
  if (req.mu != 0 || named("mu")) e.mu = req.mu;
  if (req.lr != 0 || named("lr")) e.lr = req.lr;
  if (req.epochs != 0 || named("epochs")) e.epochs = static_cast<int>(req.epochs);
  if (req.batch != 0 || named("batch")) e.batch = static_cast<int>(req.batch);
  if (req.num_u != 0 || named("num_u")) e.num_u = static_cast<int>(req.num_u);
  return e;
}

}  // namespace

PretrainNodeParams PretrainNodeParams::from_ros(const ros::NodeHandle& pnh) {
  PretrainNodeParams p;
  p.output_dir = param(pnh, "output_dir", std::string());
  if (p.output_dir.empty()) p.output_dir = default_output_dir();
  p.hidden = int_list_param(pnh, "hidden", p.hidden);
  p.activation = param(pnh, "activation", p.activation);
  p.objective = param(pnh, "objective", p.objective);
  p.precision = param(pnh, "precision", p.precision);
  p.probe_n = param(pnh, "probe_n", p.probe_n);
  p.probe_seed = param(pnh, "probe_seed", static_cast<int>(p.probe_seed));
  p.buffer_capacity = param(pnh, "buffer_capacity", p.buffer_capacity);
  p.config_dir = param(pnh, "config_dir", p.config_dir);
  require(!p.hidden.empty(), pnh, "hidden", "must not be empty");
  for (int h : p.hidden) require(h > 0, pnh, "hidden", "widths must be > 0");
  nn::parse_activation(p.activation);
  pretrain::parse_objective(p.objective);
  pretrain::parse_precision(p.precision);
  require(p.probe_n >= 2, pnh, "probe_n", "must be >= 2");
  require(p.probe_seed >= -1, pnh, "probe_seed", "must be >= 0 (random) or -1 (the first probe_n)");
  require(p.buffer_capacity >= 0, pnh, "buffer_capacity", "must be >= 0");
  // A directory without presets would make every task silently fall back to the defaults.
  require(p.config_dir.empty() || fs::is_directory(fs::path(p.config_dir) / "tasks"), pnh,
          "config_dir", "is '" + p.config_dir + "', which has no tasks/ directory of presets");
  return p;
}

std::string resolve_output(const std::string& output_dir, const std::string& output) {
  const fs::path dir = fs::weakly_canonical(fs::absolute(output_dir));
  fs::path out = output.empty() ? fs::path("pretrained_critic.safetensors") : fs::path(output);
  if (out.is_relative()) out = dir / out;
  out = fs::weakly_canonical(out);
  // Inside: dir is a proper prefix of out, component by component.
  auto d = dir.begin();
  auto o = out.begin();
  for (; d != dir.end(); ++d, ++o) {
    if (o == out.end() || *d != *o) return {};
  }
  if (o == out.end()) return {};  // the directory itself
  return out.string();
}

PretrainNode::PretrainNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), params_(PretrainNodeParams::from_ros(pnh)) {
  fs::create_directories(params_.output_dir);
  progress_pub_ = pnh_.advertise<ntk_sac::PretrainProgress>("pretrain_progress", 100);
  // A queue as large as the buffer: a fast replay (rosbag play --immediate) waits in it, never
  // dropped (roscpp drops the oldest message of a full subscriber queue).
  transition_sub_ = nh_.subscribe("transition", std::max(1, params_.buffer_capacity),
                                  &PretrainNode::on_transition, this);
  clear_service_ = pnh_.advertiseService("clear_buffer", &PretrainNode::on_clear_buffer, this);
  ros::AdvertiseServiceOptions ops = ros::AdvertiseServiceOptions::create<ntk_sac::PretrainCritic>(
      "pretrain_critic",
      [this](ntk_sac::PretrainCritic::Request& req, ntk_sac::PretrainCritic::Response& res) {
        return on_pretrain(req, res);
      },
      ros::VoidConstPtr(), &service_queue_);
  service_ = pnh_.advertiseService(ops);
  service_spinner_ = std::make_unique<ros::AsyncSpinner>(2, &service_queue_);
  service_spinner_->start();
  ROS_INFO("pretrain_node: serving %s; checkpoints go into %s", service_.getService().c_str(),
           params_.output_dir.c_str());
}

PretrainNode::~PretrainNode() {
  cancel_ = true;
  service_spinner_->stop();
}

void PretrainNode::on_transition(const ntk_sac::Transition::ConstPtr& t) {
  std::lock_guard<std::mutex> lock(buffer_mutex_);
  if (static_cast<int>(buffer_.size()) >= params_.buffer_capacity) {
    if (!buffer_full_warned_)
      ROS_WARN("pretrain_node: buffer full (%d transitions); dropping new ones",
               params_.buffer_capacity);
    buffer_full_warned_ = true;
    return;
  }
  buffer_.push_back(bag::from_message(*t, 0));
}

bool PretrainNode::on_clear_buffer(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  std::size_t cleared = 0;
  {
    std::lock_guard<std::mutex> lock(buffer_mutex_);
    cleared = buffer_.size();
    buffer_.clear();
    buffer_.shrink_to_fit();
    buffer_full_warned_ = false;
  }
  res.success = true;
  res.message = "cleared " + std::to_string(cleared) + " buffered transitions";
  ROS_INFO("pretrain_node: %s", res.message.c_str());
  return true;
}

std::string PretrainNode::prepare(const ntk_sac::PretrainCritic::Request& req,
                                  pretrain::PretrainConfig& config,
                                  pretrain::Experience& experience,
                                  pretrain::PixelExperience& pixels, pretrain::StepAudit& audit,
                                  std::string& heatmap, std::vector<std::string>& warnings) {
  for (double v : {req.a, req.b, req.mu, req.lr}) {
    if (!std::isfinite(v) || v < 0) return "a, b, mu and lr must be finite and >= 0";
  }
  for (const std::string& name : req.given) {
    if (std::find(std::begin(kGivenFields), std::end(kGivenFields), name) == std::end(kGivenFields))
      return "given names " + name + ", not one of a, b, mu, lr, epochs, batch, num_u";
  }
  for (std::uint32_t h : req.hidden) {
    if (h == 0 || h > 65536) return "hidden widths must be in 1..65536";
  }
  if (req.epochs > 100000 || req.batch > 1000000 || req.num_u > 10000)
    return "epochs, batch or num_u out of range";
  const std::string output = resolve_output(params_.output_dir, req.output);
  if (output.empty()) {
    return "output " + req.output + " is outside the output directory " + params_.output_dir;
  }
  heatmap.clear();
  if (!req.heatmap.empty()) {
    heatmap = resolve_output(params_.output_dir, req.heatmap);
    if (heatmap.empty())
      return "heatmap " + req.heatmap + " is outside the output directory " + params_.output_dir;
  }
  // Pixel bags (with ntk_sac/Frame frames) pretrain SAC+AE's pixel critic, state bags and the
  // buffer a state critic; an init_checkpoint of the other kind is refused.
  const bool pixel = !req.bags.empty() && bag::has_frames(req.bags.front());
  pixels = {};
  pretrain::PixelCriticSpec pixel_spec;
  if (!pixel && !req.init_checkpoint.empty() && pretrain::is_pixel_critic_file(req.init_checkpoint))
    return "init_checkpoint " + req.init_checkpoint +
           " is a pixel critic, the experience has states only (no frames)";
  if (pixel && !req.init_checkpoint.empty() && fs::is_regular_file(req.init_checkpoint)) {
    try {  // a state critic: "not a pixel critic (a state critic of obs_dim N); ..."
      pixel_spec = pretrain::load_pixel_critic<float>(req.init_checkpoint)->spec();
    } catch (const std::exception& e) {
      return std::string("init_checkpoint: ") + e.what() + " (the bag " + req.bags.front() +
             " is a pixel bag)";
    }
    const std::vector<int> hidden(req.hidden.begin(), req.hidden.end());
    if (!hidden.empty() && hidden != pixel_spec.hidden)
      return "hidden " + nn::format_widths(hidden) + " contradicts init_checkpoint " +
             req.init_checkpoint + ", a pixel critic of hidden " +
             nn::format_widths(pixel_spec.hidden);
  } else if (!req.init_checkpoint.empty()) {
    if (!fs::is_regular_file(req.init_checkpoint))
      return "init_checkpoint " + req.init_checkpoint + " does not exist";
    // The checkpoint's architecture is the critic's: a request naming another contradicts it.
    pretrain::CriticSpec spec;
    try {
      spec = pretrain::load_critic<float>(req.init_checkpoint).spec;
    } catch (const std::exception& e) {
      return std::string("init_checkpoint: ") + e.what();
    }
    const std::vector<int> hidden(req.hidden.begin(), req.hidden.end());
    if (!hidden.empty() && hidden != spec.hidden)
      return "hidden " + nn::format_widths(hidden) + " contradicts init_checkpoint " +
             req.init_checkpoint + ", a critic of hidden " + nn::format_widths(spec.hidden) +
             " (leave hidden empty to use the checkpoint's)";
    if (!req.activation.empty() && req.activation != nn::to_string(spec.activation))
      return "activation " + req.activation + " contradicts init_checkpoint " +
             req.init_checkpoint + ", a " + nn::to_string(spec.activation) +
             " critic (leave activation empty to use the checkpoint's)";
  }
  // Experience: bags (through the bag library, every ntk_sac/Transition topic), or the buffer.
  try {
    if (req.bags.empty()) {
      std::vector<pretrain::Transition> transitions;
      {
        std::lock_guard<std::mutex> lock(buffer_mutex_);
        transitions = buffer_;
      }
      if (transitions.empty())
        return "no bags given and no transitions buffered from " + transition_sub_.getTopic();
      experience = pretrain::make_experience(pretrain::unique_steps(transitions, &audit));
      if (audit.missing > 0)
        warnings.push_back(std::to_string(audit.missing) + " steps missing from " +
                           std::to_string(audit.episodes) +
                           " buffered episodes (first: " + audit.first_gap +
                           "): messages lost on the way; pairs join only consecutive steps");
      if (audit.duplicates > 0)
        warnings.push_back(std::to_string(audit.duplicates) +
                           " buffered (episode, step) received more than once, later copies "
                           "dropped (call ~clear_buffer between replays)");
    } else if (pixel) {
      bag::ReadOptions options;
      options.topic.clear();
      options.task = req.task;
      pixels = bag::read_pixel_experience(
          std::vector<std::string>(req.bags.begin(), req.bags.end()), options,
          pixel_spec.frame_stack, pixel_spec.image_size, /*frame_topic=*/"", &warnings);
      experience = pixels.states;
    } else {
      bag::ReadOptions options;
      options.topic.clear();  // any topic: rosbag record writes e.g. `transition`
      options.task = req.task;
      experience = bag::read_experience(std::vector<std::string>(req.bags.begin(), req.bags.end()),
                                        options, &warnings);
    }
  } catch (const std::exception& e) {
    return e.what();
  }
  if (experience.num_pairs() == 0) return "the experience has no (s, a, s', a') pairs";
  if (!req.task.empty() && req.task != experience.task) {
    return "the experience is of task " + experience.task + ", not " + req.task;
  }
  // Explicit values over the task preset over the defaults (pretrain::resolve_hyperparameters).
  config = pretrain::PretrainConfig();
  config.task = experience.task;
  try {
    // Pixel critics: the paper's a = b = 1, mu 1e-4 for every task, SAC-AE's batch of 128 (the
    // presets are those of state critics).
    auto given = explicit_hyperparameters(req);
    if (pixel && !given.batch) given.batch = 128;
    pretrain::resolve_hyperparameters(req.task.empty() ? experience.task : req.task, given, config,
                                      !pixel, params_.config_dir);
  } catch (const std::exception& e) {
    return e.what();
  }
  config.seed = req.seed;
  config.hidden.assign(req.hidden.begin(), req.hidden.end());
  if (config.hidden.empty()) config.hidden = pixel ? pixel_spec.hidden : params_.hidden;
  try {
    config.activation =
        pixel ? nn::ActivationKind::kReLU  // SAC-AE's Q trunks
              : nn::parse_activation(req.activation.empty() ? params_.activation : req.activation);
    config.objective = pretrain::parse_objective(params_.objective);
    config.precision = pretrain::parse_precision(params_.precision);
    config.init_path = req.init_checkpoint;
    config.probe_n = params_.probe_n;
    config.probe_seed = params_.probe_seed;
    config.out_path = output;
    config.metadata["pretrained_by"] = "ntk_sac/pretrain_node";
    config.validate();
  } catch (const std::exception& e) {
    return e.what();
  }
  // Everything checked: a relative output may name subdirectories of output_dir.
  std::error_code ec;
  fs::create_directories(fs::path(output).parent_path(), ec);
  if (ec) return "cannot create the directory of " + output + ": " + ec.message();
  if (!heatmap.empty()) {
    fs::create_directories(fs::path(heatmap).parent_path(), ec);
    if (ec) return "cannot create the directory of " + heatmap + ": " + ec.message();
  }
  return {};
}

bool PretrainNode::on_pretrain(ntk_sac::PretrainCritic::Request& req,
                               ntk_sac::PretrainCritic::Response& res) {
  res.success = false;
  bool expected = false;
  if (!busy_.compare_exchange_strong(expected, true)) {
    res.message = "refused: a pretraining is already running; try again when it has finished";
    ROS_WARN("pretrain_node: %s", res.message.c_str());
    return true;
  }
  struct Release {
    std::atomic<bool>& flag;
    ~Release() { flag = false; }
  } release{busy_};
  const auto start = std::chrono::steady_clock::now();
  pretrain::PretrainConfig config;
  pretrain::Experience experience;
  pretrain::PixelExperience pixels;
  pretrain::StepAudit audit;
  std::string heatmap;
  std::vector<std::string> warnings;
  const std::string problem = prepare(req, config, experience, pixels, audit, heatmap, warnings);
  if (!problem.empty()) {
    res.message = "refused: " + problem;
    ROS_WARN("pretrain_node: %s", res.message.c_str());
    return true;
  }
  for (const auto& w : warnings) ROS_WARN("pretrain_node: %s", w.c_str());
  res.transitions = static_cast<std::uint64_t>(experience.num_transitions());
  res.pairs = static_cast<std::uint64_t>(experience.num_pairs());
  res.missing_steps = static_cast<std::uint64_t>(audit.missing);
  res.repeated_steps = static_cast<std::uint64_t>(audit.duplicates);
  res.probe = pretrain::describe_probe(experience, config.probe_n, config.probe_seed);
  ROS_INFO("pretrain_node: %lld pairs of %s, a %g b %g mu %g lr %g, %d epochs of batch %d -> %s",
           static_cast<long long>(experience.num_pairs()), experience.task.c_str(), config.a,
           config.b, config.mu, config.lr, config.epochs, config.batch, config.out_path.c_str());
  try {
    const auto publish = [&](const pretrain::EpochProgress& p) {
      ntk_sac::PretrainProgress msg;
      msg.header.stamp = ros::Time::now();
      msg.epoch = p.epoch;
      msg.epochs = p.epochs;
      msg.objective = p.heads[0].j;
      msg.mean_diagonal = p.heads[0].mean_diagonal;
      msg.mean_abs_offdiagonal = p.heads[0].mean_abs_off_diagonal;
      msg.elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      progress_pub_.publish(msg);
    };
    const pretrain::PretrainResult result =
        pixels.frame_stack > 0 ? pretrain::pretrain_pixels(pixels, config, publish, &cancel_)
                               : pretrain::pretrain(experience, config, publish, &cancel_);
    res.success = result.ok();
    res.message = result.ok() ? "pretrained " + std::to_string(result.steps_per_head) +
                                    " steps per head on " + std::to_string(result.pairs) + " pairs"
                              : result.message;
    res.checkpoint = result.checkpoint;
    res.before = to_msg(result.before[0]);
    res.after = to_msg(result.after[0]);
    if (result.ok() && !heatmap.empty()) {
      // Before | after, each panel on its own colour scale (as `ntk_sac ntk --png`).
      tasks::write_png(heatmap,
                       pretrain::kernel_heatmap({result.kernel_before[0], result.kernel_after[0]}));
      res.heatmap = heatmap;
    }
    for (const auto& w : warnings) res.message += "; warning: " + w;
  } catch (const std::exception& e) {
    res.success = false;
    res.message = e.what();
  }
  res.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ROS_INFO("pretrain_node: %s (%.1f s)", res.message.c_str(), res.wall_time);
  return true;
}

}  // namespace ntk_sac::ros_nodes
