#include "ntk_sac/sac/settings.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <set>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace ntk_sac::sac {
namespace {

using Betas = std::pair<double, double>;

// ---- Values as text: the one format of YAML, the CLI and ROS parameters ------------------------

std::string format(const std::string& v) { return v; }
std::string format(bool v) { return v ? "true" : "false"; }
std::string format(double v) {
  if (std::isnan(v)) return "auto";
  char buf[32];
  for (int precision = 1; precision <= 17; ++precision) {  // the shortest text that round-trips
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}
template <typename Int, typename = std::enable_if_t<std::is_integral_v<Int>>>
std::string format(Int v) {
  return std::to_string(v);
}
std::string format(const std::vector<int>& v) { return nn::format_widths(v); }
std::string format(nn::ActivationKind v) { return nn::to_string(v); }
std::string format(nn::FeatureKind v) { return nn::to_string(v); }
std::string format(const Betas& v) { return format(v.first) + "," + format(v.second); }

std::string trimmed(const std::string& text) {
  const auto begin = text.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  return text.substr(begin, text.find_last_not_of(" \t") - begin + 1);
}

void parse(const std::string& text, std::string& v) { v = text; }
void parse(const std::string& text, bool& v) {
  const std::string t = trimmed(text);
  if (t == "true" || t == "1" || t == "yes") {
    v = true;
  } else if (t == "false" || t == "0" || t == "no") {
    v = false;
  } else {
    throw std::invalid_argument("'" + text + "' is not true or false");
  }
}
void parse(const std::string& text, double& v) {
  const std::string t = trimmed(text);
  if (t == "auto") {
    v = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  char* end = nullptr;
  v = std::strtod(t.c_str(), &end);
  if (t.empty() || *end != '\0' || !std::isfinite(v))
    throw std::invalid_argument("'" + text + "' is not a finite number");
}
template <typename Int, typename = std::enable_if_t<std::is_integral_v<Int>>>
void parse(const std::string& text, Int& v) {
  const std::string t = trimmed(text);
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (t.empty() || ec != std::errc() || end != t.data() + t.size())
    throw std::invalid_argument("'" + text + "' is not an integer in range");
}
// Also "[256, 256]": how a list given as text (e.g. `_hidden:=[256,256]`) arrives.
void parse(const std::string& text, std::vector<int>& v) {
  std::string t;
  for (char c : text)
    if (c != '[' && c != ']' && c != ' ') t += c;
  v = nn::parse_widths(t);
}
void parse(const std::string& text, nn::ActivationKind& v) {
  v = nn::parse_activation(trimmed(text));
}
void parse(const std::string& text, nn::FeatureKind& v) { v = nn::parse_features(trimmed(text)); }
void parse(const std::string& text, Betas& v) {
  const auto comma = text.find(',');
  if (comma == std::string::npos || text.find(',', comma + 1) != std::string::npos)
    throw std::invalid_argument("'" + text + "' is not two numbers like 0.9,0.999");
  parse(text.substr(0, comma), v.first);
  parse(text.substr(comma + 1), v.second);
}

template <typename T>
const char* kind_of() {
  if constexpr (std::is_same_v<T, bool>) return "flag";
  if constexpr (std::is_integral_v<T>) return "integer";
  if constexpr (std::is_same_v<T, double>) return "number";
  if constexpr (std::is_same_v<T, std::string>) return "text";
  if constexpr (std::is_same_v<T, std::vector<int>>) return "widths";
  if constexpr (std::is_same_v<T, nn::ActivationKind>) return "activation";
  if constexpr (std::is_same_v<T, nn::FeatureKind>) return "features";
  return "pair";
}

// ---- Checks ------------------------------------------------------------------------------------

template <typename T>
using Check = std::function<std::string(const T&)>;

template <typename T>
Check<T> positive() {
  return [](const T& v) { return v > 0 ? "" : "must be positive (got " + format(v) + ")"; };
}
template <typename T>
Check<T> non_negative() {
  return [](const T& v) { return v >= 0 ? "" : "must be >= 0 (got " + format(v) + ")"; };
}
template <typename T>
Check<T> between(T lo, T hi) {
  return [=](const T& v) {
    return v >= lo && v <= hi
               ? ""
               : "must be in [" + format(lo) + ", " + format(hi) + "] (got " + format(v) + ")";
  };
}
Check<double> positive_or_auto() {
  return [](const double& v) {
    return std::isnan(v) || v > 0 ? "" : "must be positive or auto (got " + format(v) + ")";
  };
}
Check<double> within(double lo, double hi, bool open_lo, bool open_hi) {
  return [=](const double& v) {
    const bool ok = (open_lo ? v > lo : v >= lo) && (open_hi ? v < hi : v <= hi);
    return ok ? std::string()
              : "must be in " + std::string(open_lo ? "(" : "[") + format(lo) + ", " + format(hi) +
                    (open_hi ? ")" : "]") + " (got " + format(v) + ")";
  };
}
Check<Betas> betas_in_unit_interval() {
  return [](const Betas& b) {
    const auto ok = [](double x) { return x >= 0 && x < 1; };
    return ok(b.first) && ok(b.second) ? "" : "must both be in [0, 1) (got " + format(b) + ")";
  };
}
Check<std::vector<int>> widths() {
  return [](const std::vector<int>& w) -> std::string {
    if (w.empty()) return "needs at least one hidden layer";
    for (int x : w)
      if (x <= 0) return "widths must be positive (got " + format(w) + ")";
    return "";
  };
}

// ---- The table ---------------------------------------------------------------------------------

struct Flags {
  bool agent = false, resumable = false;
  const char* alias = "";
};

// One setting over the value `access(config)` (a reference into TrainConfig).
template <typename Access>
Setting make(const char* name, const char* help, Access access,
             Check<std::decay_t<decltype(access(std::declval<TrainConfig&>()))>> check = {},
             Flags flags = {}) {
  using T = std::decay_t<decltype(access(std::declval<TrainConfig&>()))>;
  Setting s;
  s.name = name;
  s.alias = flags.alias;
  s.kind = kind_of<T>();
  s.help = help;
  s.agent = flags.agent;
  s.resumable = flags.resumable;
  s.get = [access](const TrainConfig& c) { return format(access(const_cast<TrainConfig&>(c))); };
  s.parse = [access](TrainConfig& c, const std::string& text) {
    T value{};
    parse(text, value);
    access(c) = value;
  };
  s.check = [access, check](const TrainConfig& c) {
    return check ? check(access(const_cast<TrainConfig&>(c))) : std::string();
  };
  return s;
}

// Adam's two betas as one setting over two fields of SacConfig.
Setting betas(const char* name, const char* help, double SacConfig::*beta1,
              double SacConfig::*beta2) {
  Setting s;
  s.name = name;
  s.kind = "pair";
  s.help = help;
  s.agent = true;
  s.get = [=](const TrainConfig& c) { return format(Betas{c.sac.*beta1, c.sac.*beta2}); };
  s.parse = [=](TrainConfig& c, const std::string& text) {
    Betas b;
    parse(text, b);
    c.sac.*beta1 = b.first;
    c.sac.*beta2 = b.second;
  };
  s.check = [=](const TrainConfig& c) {
    return betas_in_unit_interval()(Betas{c.sac.*beta1, c.sac.*beta2});
  };
  return s;
}

// SAC+AE's decoder as pixel | none over PixelSacConfig::decoder.
Setting decoder_setting() {
  Setting s;
  s.name = "decoder";
  s.kind = "text";
  s.help =
      "pixels: pixel (SAC+AE: the decoder's reconstruction loss trains the encoder too) or "
      "none (pixel SAC without it)";
  s.agent = true;
  s.get = [](const TrainConfig& c) { return std::string(c.pixel.decoder ? "pixel" : "none"); };
  s.parse = [](TrainConfig& c, const std::string& text) {
    const std::string t = trimmed(text);
    if (t != "pixel" && t != "none")
      throw std::invalid_argument("'" + text + "' is not pixel or none");
    c.pixel.decoder = t == "pixel";
  };
  s.check = [](const TrainConfig&) { return std::string(); };
  return s;
}

std::vector<Setting> make_table() {
  using I64 = std::int64_t;
  const Flags agent{true, false, ""};
  const Flags resumable{false, true, ""};
  auto agent_alias = [](const char* alias) { return Flags{true, false, alias}; };
  return {
      // The run.
      make(
          "task", "task name (`ntk_sac tasks`); agent_node: the simulator's task",
          [](auto& c) -> auto& { return c.task; }),
      make(
          "action_repeat",
          "control steps per agent step (rewards summed); 0: 1 for state runs, the task's "
          "PlaNet value for pixel runs (pixels.action_repeat in config/tasks/<task>.yaml); "
          "agent_node: the simulator's",
          [](auto& c) -> auto& { return c.action_repeat; }, non_negative<int>()),
      make(
          "steps", "training environment steps (agent steps) in all",
          [](auto& c) -> auto& { return c.steps; }, positive<I64>(), resumable),
      make(
          "seed", "seed of the networks, the replay sampling, the policy noise and the episodes",
          [](auto& c) -> auto& { return c.seed; }),
      make(
          "out", "run directory: config.yaml, CSVs, checkpoints; a run there is resumed",
          [](auto& c) -> auto& { return c.out; }, {}, resumable),
      make(
          "critic_init",
          "double critic (safetensors) both critics and the target start from (a pixel run: a "
          "pixel critic, encoder included, whose convolutions the actor shares); "
          "empty: the agent's own random initialisation (only read when a run starts)",
          [](auto& c) -> auto& { return c.critic_init; }, {}, resumable),
      make(
          "eval_every",
          "evaluate after the training episode in which the step count reaches a "
          "multiple of this (and at the end)",
          [](auto& c) -> auto& { return c.eval_every; }, positive<I64>()),
      make(
          "eval_episodes", "deterministic episodes per evaluation (0: none)",
          [](auto& c) -> auto& { return c.eval_episodes; }, non_negative<int>()),
      make(
          "checkpoint_every", "training steps between checkpoints (also at the end and on SIGINT)",
          [](auto& c) -> auto& { return c.checkpoint_every; }, positive<I64>()),
      make(
          "checkpoint_replay",
          "store the replay buffer in checkpoints (false: smaller files, "
          "no resume)",
          [](auto& c) -> auto& { return c.checkpoint_replay; }),
      make(
          "log_every", "training steps between train.csv rows (and train_stats messages)",
          [](auto& c) -> auto& { return c.log_every; }, positive<I64>()),
      make(
          "ntk_every",
          "updates between rows of ntk.csv, the critic's NTK and TD interference on a fixed "
          "probe (0: no monitoring)",
          [](auto& c) -> auto& { return c.ntk_every; }, non_negative<I64>()),
      make(
          "ntk_probe",
          "transitions of the NTK probe, drawn from the replay buffer when the first update is due",
          [](auto& c) -> auto& { return c.ntk_probe; }, between<int>(2, 4096)),
      make(
          "progress_seconds", "seconds between progress lines",
          [](auto& c) -> auto& { return c.progress_seconds; }, non_negative<double>(), resumable),
      make(
          "threads", "GEMM threads; 0: 2 for widths >= 256 on two cores or more, else 1",
          [](auto& c) -> auto& { return c.threads; }, non_negative<int>(), resumable),
      // The agent (pytorch_sac's config/agent/sac.yaml).
      make(
          "hidden", "hidden widths of actor and critic, e.g. 1024,1024",
          [](auto& c) -> auto& { return c.sac.hidden; }, widths(), agent),
      make(
          "activation", "hidden activation of actor and critic: relu or tanh",
          [](auto& c) -> auto& { return c.sac.activation; }, {}, agent),
      make(
          "critic_features",
          "first layer of each critic head on concat(obs, action): none (Linear), lff (learned "
          "Fourier features sin(pi (W x + c)), FFN) or rff (the same with W frozen)",
          [](auto& c) -> auto& { return c.sac.critic_features; }, {}, agent),
      make(
          "fourier_scale",
          "the critic's Fourier features draw W ~ N(0, (scale / inputs)^2); auto: FFN's scale "
          "for the task (fourier.scale in config/tasks/<task>.yaml)",
          [](auto& c) -> auto& { return c.sac.fourier_scale; }, positive_or_auto(), agent),
      make(
          "fourier_width",
          "Fourier features of each critic head; 0: 40 x (obs + action dims), FFN's",
          [](auto& c) -> auto& { return c.sac.fourier_width; }, non_negative<int>(), agent),
      make(
          "actor_features",
          "first layer of the actor on obs: none, lff or rff (as critic_features)",
          [](auto& c) -> auto& { return c.sac.actor_features; }, {}, agent),
      make(
          "actor_fourier_scale", "scale of the actor's Fourier features; auto: fourier_scale's",
          [](auto& c) -> auto& { return c.sac.actor_fourier_scale; }, positive_or_auto(), agent),
      make(
          "actor_fourier_width", "Fourier features of the actor; 0: 40 x obs dims, FFN's",
          [](auto& c) -> auto& { return c.sac.actor_fourier_width; }, non_negative<int>(), agent),
      make(
          "log_std_min", "lower bound of the actor's log standard deviation",
          [](auto& c) -> auto& { return c.sac.log_std_min; }, {}, agent),
      make(
          "log_std_max", "upper bound of the actor's log standard deviation",
          [](auto& c) -> auto& { return c.sac.log_std_max; }, {}, agent),
      make(
          "batch_size", "transitions per update", [](auto& c) -> auto& { return c.sac.batch_size; },
          positive<int>(), agent_alias("batch")),
      make(
          "discount", "discount factor gamma", [](auto& c) -> auto& { return c.sac.discount; },
          within(0, 1, false, false), agent),
      make(
          "init_temperature", "initial alpha",
          [](auto& c) -> auto& { return c.sac.init_temperature; }, positive<double>(), agent),
      make(
          "learnable_temperature", "learn alpha (false: alpha stays init_temperature)",
          [](auto& c) -> auto& { return c.sac.learnable_temperature; }, {}, agent),
      make(
          "target_entropy", "target entropy of the temperature loss; auto: -|A|",
          [](auto& c) -> auto& { return c.sac.target_entropy; }, {}, agent),
      make(
          "actor_lr", "actor learning rate (Adam)", [](auto& c) -> auto& { return c.sac.actor_lr; },
          positive<double>(), agent),
      make(
          "critic_lr", "critic learning rate (Adam)",
          [](auto& c) -> auto& { return c.sac.critic_lr; }, positive<double>(), agent),
      make(
          "alpha_lr", "temperature learning rate (Adam)",
          [](auto& c) -> auto& { return c.sac.alpha_lr; }, positive<double>(), agent),
      betas("actor_betas", "actor Adam betas", &SacConfig::actor_beta1, &SacConfig::actor_beta2),
      betas("critic_betas", "critic Adam betas", &SacConfig::critic_beta1,
            &SacConfig::critic_beta2),
      betas("alpha_betas", "temperature Adam betas", &SacConfig::alpha_beta1,
            &SacConfig::alpha_beta2),
      make(
          "critic_tau", "soft target update coefficient",
          [](auto& c) -> auto& { return c.sac.critic_tau; }, within(0, 1, true, false),
          agent_alias("tau")),
      make(
          "actor_update_frequency", "updates per actor and temperature update",
          [](auto& c) -> auto& { return c.sac.actor_update_frequency; }, positive<int>(),
          agent_alias("actor_update_every")),
      make(
          "critic_target_update_frequency", "updates per soft target update",
          [](auto& c) -> auto& { return c.sac.critic_target_update_frequency; }, positive<int>(),
          agent_alias("target_update_every")),
      make(
          "replay_capacity", "replay buffer capacity in transitions",
          [](auto& c) -> auto& { return c.sac.replay_capacity; }, positive<I64>(),
          agent_alias("capacity")),
      make(
          "num_seed_steps", "uniform random actions and no updates for this many first steps",
          [](auto& c) -> auto& { return c.sac.num_seed_steps; }, non_negative<I64>(),
          agent_alias("seed_steps")),
      make(
          "parallel_critics",
          "with 2+ threads, Q1 and Q2 on one thread each (false: one after "
          "the other on all threads)",
          [](auto& c) -> auto& { return c.sac.parallel_critics; }, {}, agent),
      // The pixel agent, SAC+AE (pytorch_sac_ae's train.py); discount and init_temperature above
      // are shared, the settings above them are the state agent's.
      make(
          "pixels",
          "train SAC+AE from frames of the task's camera (pytorch_sac_ae) instead of the state",
          [](auto& c) -> auto& { return c.pixels; }, {}, agent),
      make(
          "image_size", "pixels: square RGB frames of this many pixels a side",
          [](auto& c) -> auto& { return c.pixel.image_size; }, between<int>(8, 1024), agent),
      make(
          "frame_stack", "pixels: frames stacked along the channels per observation",
          [](auto& c) -> auto& { return c.pixel.frame_stack; }, between<int>(1, 16), agent),
      decoder_setting(),
      make(
          "pixel_hidden", "pixels: hidden widths of the actor trunk and of each Q head",
          [](auto& c) -> auto& { return c.pixel.hidden; }, widths(), agent),
      make(
          "pixel_feature_dim", "pixels: the encoder's output features (fc, LayerNorm, tanh)",
          [](auto& c) -> auto& { return c.pixel.feature_dim; }, positive<int>(), agent),
      make(
          "pixel_batch_size", "pixels: transitions per update",
          [](auto& c) -> auto& { return c.pixel.batch_size; }, positive<int>(), agent),
      make(
          "pixel_actor_lr", "pixels: actor learning rate (Adam)",
          [](auto& c) -> auto& { return c.pixel.actor_lr; }, positive<double>(), agent),
      make(
          "pixel_critic_lr", "pixels: learning rate of the critic and its encoder (Adam)",
          [](auto& c) -> auto& { return c.pixel.critic_lr; }, positive<double>(), agent),
      make(
          "pixel_encoder_lr", "pixels: learning rate of the encoder's reconstruction step (Adam)",
          [](auto& c) -> auto& { return c.pixel.encoder_lr; }, positive<double>(), agent),
      make(
          "pixel_decoder_lr", "pixels: decoder learning rate (Adam)",
          [](auto& c) -> auto& { return c.pixel.decoder_lr; }, positive<double>(), agent),
      make(
          "pixel_alpha_lr", "pixels: temperature learning rate (Adam)",
          [](auto& c) -> auto& { return c.pixel.alpha_lr; }, positive<double>(), agent),
      make(
          "pixel_actor_beta1", "pixels: actor Adam beta1 (beta2 0.999)",
          [](auto& c) -> auto& { return c.pixel.actor_beta1; }, within(0, 1, false, true), agent),
      make(
          "pixel_critic_beta1", "pixels: critic and encoder Adam beta1 (beta2 0.999)",
          [](auto& c) -> auto& { return c.pixel.critic_beta1; }, within(0, 1, false, true), agent),
      make(
          "pixel_alpha_beta1", "pixels: temperature Adam beta1 (beta2 0.999)",
          [](auto& c) -> auto& { return c.pixel.alpha_beta1; }, within(0, 1, false, true), agent),
      make(
          "pixel_critic_tau", "pixels: soft target update coefficient of the Q heads",
          [](auto& c) -> auto& { return c.pixel.critic_tau; }, within(0, 1, true, false), agent),
      make(
          "pixel_encoder_tau", "pixels: soft target update coefficient of the encoder",
          [](auto& c) -> auto& { return c.pixel.encoder_tau; }, within(0, 1, true, false), agent),
      make(
          "pixel_actor_update_frequency", "pixels: updates per actor and temperature update",
          [](auto& c) -> auto& { return c.pixel.actor_update_frequency; }, positive<int>(), agent),
      make(
          "pixel_target_update_frequency", "pixels: updates per soft target update",
          [](auto& c) -> auto& { return c.pixel.critic_target_update_frequency; }, positive<int>(),
          agent),
      make(
          "decoder_update_frequency", "pixels: updates per decoder update",
          [](auto& c) -> auto& { return c.pixel.decoder_update_frequency; }, positive<int>(),
          agent),
      make(
          "decoder_latent_lambda", "pixels: weight of the latent L2 penalty mean(|h|^2 / 2)",
          [](auto& c) -> auto& { return c.pixel.decoder_latent_lambda; }, non_negative<double>(),
          agent),
      make(
          "decoder_weight_decay", "pixels: the decoder Adam's weight decay",
          [](auto& c) -> auto& { return c.pixel.decoder_weight_decay; }, non_negative<double>(),
          agent),
      make(
          "pixel_log_std_min", "pixels: lower bound of the actor's log standard deviation",
          [](auto& c) -> auto& { return c.pixel.log_std_min; }, {}, agent),
      make(
          "pixel_log_std_max", "pixels: upper bound of the actor's log standard deviation",
          [](auto& c) -> auto& { return c.pixel.log_std_max; }, {}, agent),
      make(
          "pixel_replay_capacity",
          "pixels: frames the replay buffer keeps (each stored once, 8-bit)",
          [](auto& c) -> auto& { return c.pixel.replay_capacity; }, positive<I64>(), agent),
      make(
          "pixel_init_steps", "pixels: uniform random actions and no updates for this many steps",
          [](auto& c) -> auto& { return c.pixel.init_steps; }, non_negative<I64>(), agent),
  };
}

std::string underscored(std::string name) {
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

// Every setting's check, then the checks that tie two settings.
void validate_settings(const TrainConfig& c, bool agent_only) {
  for (const Setting& s : train_settings()) {
    if (agent_only && !s.agent) continue;
    const std::string problem = s.check(c);
    require(problem.empty(), s.name + ": " + problem);
  }
  require(c.sac.log_std_min < c.sac.log_std_max, "log_std_min must be below log_std_max");
  // Networks are built with numbers: auto must have been resolved (resolve_fourier_scales()).
  const bool critic_auto =
      c.sac.critic_features != nn::FeatureKind::kNone && std::isnan(c.sac.fourier_scale);
  const bool actor_auto =
      c.sac.actor_features != nn::FeatureKind::kNone && std::isnan(c.sac.actor_fourier_scale);
  if (c.pixels) {
    require(c.sac.critic_features == nn::FeatureKind::kNone &&
                c.sac.actor_features == nn::FeatureKind::kNone,
            "critic_features, actor_features: Fourier features are for state runs, not pixels");
    c.pixel_agent().validate();
  }
  require(!critic_auto && !actor_auto,
          std::string(critic_auto ? "fourier_scale" : "actor_fourier_scale") +
              ": auto is FFN's scale for the task and is resolved by a training run; the agent "
              "alone needs a positive number");
}

// YAML value as the table's text: sequences become comma lists.
std::string as_text(const YAML::Node& node, const std::string& key) {
  if (node.IsScalar()) return node.Scalar();
  if (node.IsNull()) return "";
  if (node.IsSequence()) {
    std::string text;
    for (const auto& item : node) {
      require(item.IsScalar(), "config.yaml line " + std::to_string(node.Mark().line + 1) + ": " +
                                   key + " holds a nested list");
      text += (text.empty() ? "" : ",") + item.Scalar();
    }
    return text;
  }
  throw std::invalid_argument("config.yaml line " + std::to_string(node.Mark().line + 1) + ": " +
                              key + " is a mapping, not a value");
}

}  // namespace

std::string Setting::option() const {
  std::string o = name;
  std::replace(o.begin(), o.end(), '_', '-');
  return "--" + o;
}

std::string Setting::default_text() const { return get(TrainConfig{}); }

void Setting::set(TrainConfig& config, const std::string& value) const {
  try {
    parse(config, value);
  } catch (const std::exception& e) {
    throw std::invalid_argument(name + ": " + e.what());
  }
}

const std::vector<Setting>& train_settings() {
  static const std::vector<Setting> table = make_table();
  return table;
}

const Setting& find_setting(const std::string& name) {
  const std::string key = underscored(name);
  for (const Setting& s : train_settings())
    if (s.name == key || (!s.alias.empty() && s.alias == key)) return s;
  std::string known;
  for (const Setting& s : train_settings()) known += (known.empty() ? "" : ", ") + s.name;
  throw std::invalid_argument("unknown setting '" + name + "' (settings: " + known + ")");
}

std::string settings_markdown() {
  std::string out = "| setting | option | default | what |\n|---|---|---|---|\n";
  for (const Setting& s : train_settings()) {
    std::string option = "`" + s.option() + "`";
    if (!s.alias.empty()) {
      std::string alias = s.alias;
      std::replace(alias.begin(), alias.end(), '_', '-');
      option += ", `--" + alias + "`";
    }
    const std::string value = s.default_text();
    out += "| `" + s.name + "` | " + option + " | " +
           (value.empty() ? "(empty)" : "`" + value + "`") + " | " + s.help +
           (s.resumable ? " (may change on resume)" : "") + " |\n";
  }
  return out;
}

void SacConfig::validate() const {
  TrainConfig c;
  c.sac = *this;
  validate_settings(c, /*agent_only=*/true);
}

void TrainConfig::validate() const {
  require(!task.empty(), "task: required");
  TrainConfig resolved = *this;
  resolve_fourier_scales(resolved);
  resolve_action_repeat(resolved);
  validate_settings(resolved, /*agent_only=*/false);
}

std::optional<int> pixel_action_repeat_preset(const std::string& task) {
  const std::string path = config_directory() + "/tasks/" + task + ".yaml";
  if (!std::filesystem::is_regular_file(path)) return std::nullopt;
  try {
    const YAML::Node repeat = YAML::LoadFile(path)["pixels"]["action_repeat"];
    if (!repeat) return std::nullopt;
    const int v = repeat.as<int>();
    require(v >= 1, "pixels.action_repeat must be a positive integer");
    return v;
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

void resolve_action_repeat(TrainConfig& c) {
  if (c.action_repeat != 0) return;
  if (!c.pixels) {
    c.action_repeat = 1;  // pytorch_sac on DMC
    return;
  }
  const auto preset = pixel_action_repeat_preset(c.task);
  require(preset.has_value(),
          "action_repeat: 0 (auto), but there is no pixel action repeat for "
          "task '" +
              c.task + "' (pixels.action_repeat in " + config_directory() + "/tasks/" + c.task +
              ".yaml): give action_repeat a positive number");
  c.action_repeat = *preset;
}

std::optional<double> fourier_scale_preset(const std::string& task) {
  const std::string path = config_directory() + "/tasks/" + task + ".yaml";
  if (!std::filesystem::is_regular_file(path)) return std::nullopt;
  try {
    const YAML::Node scale = YAML::LoadFile(path)["fourier"]["scale"];
    if (!scale) return std::nullopt;
    const double v = scale.as<double>();
    require(v > 0 && std::isfinite(v), "fourier.scale must be a positive number");
    return v;
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

void resolve_fourier_scales(TrainConfig& c) {
  SacConfig& s = c.sac;
  const bool critic = s.critic_features != nn::FeatureKind::kNone;
  const bool actor = s.actor_features != nn::FeatureKind::kNone;
  if (std::isnan(s.fourier_scale) && (critic || (actor && std::isnan(s.actor_fourier_scale)))) {
    const auto preset = fourier_scale_preset(c.task);
    require(preset.has_value(),
            "fourier_scale: auto, but there is no FFN scale for task '" + c.task +
                "' (fourier.scale in " + config_directory() + "/tasks/" + c.task +
                ".yaml; FFN's paper gives one for acrobot_swingup, cheetah_run, finger_turn_hard, "
                "hopper_hop, humanoid_run, quadruped_run, quadruped_walk, walker_run): give "
                "fourier_scale a positive number");
    s.fourier_scale = *preset;
  }
  if (actor && std::isnan(s.actor_fourier_scale)) s.actor_fourier_scale = s.fourier_scale;
}

std::string to_yaml(const TrainConfig& c) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  for (const Setting& s : train_settings()) {
    e << YAML::Key << s.name << YAML::Value << s.get(c) << YAML::Comment(s.help);
  }
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

TrainConfig train_config_from_yaml(const std::string& text) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(std::string("config.yaml: ") + e.what());
  }
  require(root.IsMap(), "config.yaml: not a mapping of settings");
  TrainConfig c;
  std::set<std::string> seen;
  try {
    for (const auto& kv : root) {
      require(kv.first.IsScalar(), "config.yaml line " + std::to_string(kv.first.Mark().line + 1) +
                                       ": a setting name expected");
      const std::string key = kv.first.as<std::string>();
      const std::string where = "config.yaml line " + std::to_string(kv.first.Mark().line + 1);
      require(seen.insert(key).second, where + ": '" + key + "' given twice");
      try {
        const Setting& setting = find_setting(key);
        require(setting.name == key,
                "unknown setting '" + key + "' (did you mean " + setting.name + "?)");
        setting.set(c, as_text(kv.second, key));
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(where + ": " + e.what());
      }
    }
  } catch (const YAML::Exception& e) {  // a shape not expected anywhere in the table
    throw std::invalid_argument(std::string("config.yaml: ") + e.what());
  }
  return c;
}

}  // namespace ntk_sac::sac
