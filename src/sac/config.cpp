#include "ntk_sac/sac/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace ntk_sac::sac {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

}  // namespace

void SacConfig::validate() const {
  require(!hidden.empty(), "hidden: at least one hidden layer is needed");
  for (int w : hidden) require(w > 0, "hidden: widths must be positive");
  require(batch_size > 0, "batch must be positive (got " + std::to_string(batch_size) + ")");
  require(discount >= 0 && discount <= 1, "discount must be in [0, 1]");
  require(init_temperature > 0, "init_temperature must be positive");
  require(log_std_min < log_std_max, "log_std_min must be below log_std_max");
  for (double lr : {actor_lr, critic_lr, alpha_lr})
    require(lr > 0, "learning rates must be positive");
  for (double b : {actor_beta1, actor_beta2, critic_beta1, critic_beta2, alpha_beta1, alpha_beta2})
    require(b >= 0 && b < 1, "Adam betas must be in [0, 1)");
  require(critic_tau > 0 && critic_tau <= 1, "critic_tau must be in (0, 1]");
  require(actor_update_frequency > 0 && critic_target_update_frequency > 0,
          "update frequencies must be positive");
  require(replay_capacity > 0, "replay_capacity must be positive");
  require(num_seed_steps >= 0, "seed_steps must be non-negative");
}

void TrainConfig::validate() const {
  require(!task.empty(), "--task is required");
  require(steps > 0, "--steps must be positive (got " + std::to_string(steps) + ")");
  require(action_repeat > 0, "--action-repeat must be positive");
  require(!out.empty(), "--out is required");
  require(eval_every > 0, "--eval-every must be positive");
  require(eval_episodes >= 0, "--eval-episodes must be non-negative");
  require(checkpoint_every > 0, "--checkpoint-every must be positive");
  require(log_every > 0, "--log-every must be positive");
  require(threads >= 0, "--threads must be non-negative");
  sac.validate();
}

int default_threads(const SacConfig& sac) {
  int widest = 0;
  for (int w : sac.hidden) widest = std::max(widest, w);
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return widest >= 256 ? std::min(2, cores) : 1;
}

int TrainConfig::resolved_threads() const { return threads > 0 ? threads : default_threads(sac); }

std::string to_yaml(const TrainConfig& c) {
  YAML::Emitter e;
  e.SetDoublePrecision(15);  // shortest text that round-trips decimal settings like 0.99
  e << YAML::BeginMap;
  e << YAML::Key << "task" << YAML::Value << c.task;
  e << YAML::Key << "action_repeat" << YAML::Value << c.action_repeat;
  e << YAML::Key << "steps" << YAML::Value << c.steps;
  e << YAML::Key << "seed" << YAML::Value << c.seed;
  e << YAML::Key << "out" << YAML::Value << c.out;
  e << YAML::Key << "critic_init" << YAML::Value << c.critic_init;
  e << YAML::Key << "eval_every" << YAML::Value << c.eval_every;
  e << YAML::Key << "eval_episodes" << YAML::Value << c.eval_episodes;
  e << YAML::Key << "checkpoint_every" << YAML::Value << c.checkpoint_every;
  e << YAML::Key << "log_every" << YAML::Value << c.log_every;
  e << YAML::Key << "progress_seconds" << YAML::Value << c.progress_seconds;
  e << YAML::Key << "threads" << YAML::Value << c.threads;
  const SacConfig& s = c.sac;
  e << YAML::Key << "agent" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "hidden" << YAML::Value << nn::format_widths(s.hidden);
  e << YAML::Key << "activation" << YAML::Value << nn::to_string(s.activation);
  e << YAML::Key << "log_std_min" << YAML::Value << s.log_std_min;
  e << YAML::Key << "log_std_max" << YAML::Value << s.log_std_max;
  e << YAML::Key << "batch_size" << YAML::Value << s.batch_size;
  e << YAML::Key << "discount" << YAML::Value << s.discount;
  e << YAML::Key << "init_temperature" << YAML::Value << s.init_temperature;
  e << YAML::Key << "learnable_temperature" << YAML::Value << s.learnable_temperature;
  e << YAML::Key << "target_entropy" << YAML::Value
    << (std::isnan(s.target_entropy) ? std::string("auto") : std::to_string(s.target_entropy));
  e << YAML::Key << "actor_lr" << YAML::Value << s.actor_lr;
  e << YAML::Key << "critic_lr" << YAML::Value << s.critic_lr;
  e << YAML::Key << "alpha_lr" << YAML::Value << s.alpha_lr;
  e << YAML::Key << "actor_betas" << YAML::Value << YAML::Flow << YAML::BeginSeq << s.actor_beta1
    << s.actor_beta2 << YAML::EndSeq;
  e << YAML::Key << "critic_betas" << YAML::Value << YAML::Flow << YAML::BeginSeq << s.critic_beta1
    << s.critic_beta2 << YAML::EndSeq;
  e << YAML::Key << "alpha_betas" << YAML::Value << YAML::Flow << YAML::BeginSeq << s.alpha_beta1
    << s.alpha_beta2 << YAML::EndSeq;
  e << YAML::Key << "critic_tau" << YAML::Value << s.critic_tau;
  e << YAML::Key << "actor_update_frequency" << YAML::Value << s.actor_update_frequency;
  e << YAML::Key << "critic_target_update_frequency" << YAML::Value
    << s.critic_target_update_frequency;
  e << YAML::Key << "replay_capacity" << YAML::Value << s.replay_capacity;
  e << YAML::Key << "num_seed_steps" << YAML::Value << s.num_seed_steps;
  e << YAML::Key << "parallel_critics" << YAML::Value << s.parallel_critics;
  e << YAML::EndMap;
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

TrainConfig train_config_from_yaml(const std::string& text) {
  const YAML::Node root = YAML::Load(text);
  if (!root.IsMap()) throw std::invalid_argument("config.yaml: not a mapping");
  TrainConfig c;
  std::set<std::string> known;
  auto get = [&](const YAML::Node& node, const std::string& key, auto& value) {
    known.insert(key);
    if (node[key]) value = node[key].as<std::decay_t<decltype(value)>>();
  };
  get(root, "task", c.task);
  get(root, "action_repeat", c.action_repeat);
  get(root, "steps", c.steps);
  get(root, "seed", c.seed);
  get(root, "out", c.out);
  get(root, "critic_init", c.critic_init);
  get(root, "eval_every", c.eval_every);
  get(root, "eval_episodes", c.eval_episodes);
  get(root, "checkpoint_every", c.checkpoint_every);
  get(root, "log_every", c.log_every);
  get(root, "progress_seconds", c.progress_seconds);
  get(root, "threads", c.threads);
  known.insert("agent");
  for (const auto& kv : root)
    if (!known.count(kv.first.as<std::string>()))
      throw std::invalid_argument("config.yaml: unknown key '" + kv.first.as<std::string>() + "'");
  const YAML::Node a = root["agent"];
  if (!a) return c;
  SacConfig& s = c.sac;
  known.clear();
  std::string hidden = nn::format_widths(s.hidden), activation = nn::to_string(s.activation);
  std::string target_entropy = "auto";
  std::vector<double> actor_betas{s.actor_beta1, s.actor_beta2},
      critic_betas{s.critic_beta1, s.critic_beta2}, alpha_betas{s.alpha_beta1, s.alpha_beta2};
  get(a, "hidden", hidden);
  get(a, "activation", activation);
  get(a, "log_std_min", s.log_std_min);
  get(a, "log_std_max", s.log_std_max);
  get(a, "batch_size", s.batch_size);
  get(a, "discount", s.discount);
  get(a, "init_temperature", s.init_temperature);
  get(a, "learnable_temperature", s.learnable_temperature);
  get(a, "target_entropy", target_entropy);
  get(a, "actor_lr", s.actor_lr);
  get(a, "critic_lr", s.critic_lr);
  get(a, "alpha_lr", s.alpha_lr);
  get(a, "actor_betas", actor_betas);
  get(a, "critic_betas", critic_betas);
  get(a, "alpha_betas", alpha_betas);
  get(a, "critic_tau", s.critic_tau);
  get(a, "actor_update_frequency", s.actor_update_frequency);
  get(a, "critic_target_update_frequency", s.critic_target_update_frequency);
  get(a, "replay_capacity", s.replay_capacity);
  get(a, "num_seed_steps", s.num_seed_steps);
  get(a, "parallel_critics", s.parallel_critics);
  for (const auto& kv : a)
    if (!known.count(kv.first.as<std::string>()))
      throw std::invalid_argument("config.yaml: unknown agent key '" + kv.first.as<std::string>() +
                                  "'");
  s.hidden = nn::parse_widths(hidden);
  s.activation = nn::parse_activation(activation);
  s.target_entropy = target_entropy == "auto" ? std::numeric_limits<double>::quiet_NaN()
                                              : std::stod(target_entropy);
  for (auto* betas : {&actor_betas, &critic_betas, &alpha_betas})
    if (betas->size() != 2) throw std::invalid_argument("config.yaml: betas need two values");
  s.actor_beta1 = actor_betas[0], s.actor_beta2 = actor_betas[1];
  s.critic_beta1 = critic_betas[0], s.critic_beta2 = critic_betas[1];
  s.alpha_beta1 = alpha_betas[0], s.alpha_beta2 = alpha_betas[1];
  return c;
}

}  // namespace ntk_sac::sac
