#include "ntk_sac/pretrain/pretrainer.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "ntk_sac/pretrain/objective.h"

namespace ntk_sac::pretrain {

Objective parse_objective(const std::string& s) {
  if (s == "surrogate") return Objective::kSurrogate;
  if (s == "exact") return Objective::kExact;
  throw std::invalid_argument("unknown objective '" + s + "' (expected surrogate or exact)");
}

Precision parse_precision(const std::string& s) {
  if (s == "auto") return Precision::kAuto;
  if (s == "float") return Precision::kFloat;
  if (s == "double") return Precision::kDouble;
  throw std::invalid_argument("unknown precision '" + s + "' (expected auto, float or double)");
}

std::string to_string(Objective o) { return o == Objective::kExact ? "exact" : "surrogate"; }

std::string to_string(Precision p) {
  return p == Precision::kAuto ? "auto" : (p == Precision::kFloat ? "float" : "double");
}

void PretrainConfig::validate() const {
  auto bad = [](const std::string& what) { throw std::invalid_argument(what); };
  if (!(a >= 0) || !(b >= 0) || !std::isfinite(a) || !std::isfinite(b) || a + b == 0)
    bad("a and b must be finite, non-negative and not both zero");
  if (!(mu > 0) || !std::isfinite(mu)) bad("mu must be positive");
  if (!(lr > 0) || !std::isfinite(lr)) bad("lr must be positive");
  if (epochs < 0) bad("epochs must be >= 0");
  if (batch <= 0) bad("batch must be positive");
  if (num_u <= 0) bad("num_u must be positive");
  if (probe_n <= 0) bad("probe_n must be positive");
  if (init_path.empty()) {
    if (hidden.empty()) bad("hidden needs at least one layer");
    for (int w : hidden)
      if (w <= 0) bad("hidden widths must be positive");
  }
}

bool PretrainConfig::use_double() const {
  if (objective == Objective::kExact) return true;  // central differences need double
  if (precision == Precision::kAuto) return mu < 1e-4;
  return precision == Precision::kDouble;
}

std::string config_directory() {
  if (const char* env = std::getenv("NTK_SAC_CONFIG_DIR")) return env;
#ifdef NTK_SAC_SOURCE_CONFIG_DIR
  if (std::filesystem::is_directory(NTK_SAC_SOURCE_CONFIG_DIR)) return NTK_SAC_SOURCE_CONFIG_DIR;
#endif
#ifdef NTK_SAC_INSTALL_CONFIG_DIR
  return NTK_SAC_INSTALL_CONFIG_DIR;
#else
  return "config";
#endif
}

bool apply_task_preset(const std::string& task, PretrainConfig& config,
                       const std::string& config_dir) {
  const std::string dir = config_dir.empty() ? config_directory() : config_dir;
  const std::string path = dir + "/tasks/" + task + ".yaml";
  if (!std::filesystem::is_regular_file(path)) return false;
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
  const YAML::Node p = root["pretrain"] ? root["pretrain"] : root;
  try {
    for (const auto& kv : p) {
      const auto key = kv.first.as<std::string>();
      if (key == "a")
        config.a = kv.second.as<double>();
      else if (key == "b")
        config.b = kv.second.as<double>();
      else if (key == "mu")
        config.mu = kv.second.as<double>();
      else if (key == "lr")
        config.lr = kv.second.as<double>();
      else if (key == "epochs")
        config.epochs = kv.second.as<int>();
      else if (key == "batch")
        config.batch = kv.second.as<int>();
      else if (key == "num_u")
        config.num_u = kv.second.as<int>();
      else
        throw std::invalid_argument("unknown key '" + key + "'");
    }
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
  return true;
}

namespace {

using Clock = std::chrono::steady_clock;

// The NTK of a head as it is saved (float32 parameters), so it equals `ntk_sac ntk` on the file.
template <typename T>
nn::MatrixD saved_head_kernel(const CriticSpec& spec, const nn::Network<T>& head,
                              const nn::MatrixD& probe) {
  auto net = nn::make_mlp<double>(spec.mlp());
  net.parameters() = head.parameters().template cast<float>().template cast<double>();
  return ntk(net, probe);
}

template <typename T>
PretrainResult run(const Experience& ex, PretrainConfig cfg, const DoubleCritic<double>& init,
                   const ProgressCallback& progress, const std::atomic<bool>* cancel) {
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  PretrainResult result;
  result.pairs = ex.num_pairs();

  DoubleCritic<T> critic;
  critic.spec = init.spec;
  critic.metadata = init.metadata;
  for (int h = 0; h < 2; ++h) {
    critic.q[std::size_t(h)] = nn::make_mlp<T>(init.spec.mlp());
    critic.q[std::size_t(h)].copy_parameters_from(init.q[std::size_t(h)]);
  }
  for (const auto& kv : cfg.metadata) critic.metadata[kv.first] = kv.second;
  auto& meta = critic.metadata;
  meta["task"] = ex.task;
  meta["pretrain.objective"] = to_string(cfg.objective);
  auto num = [](double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  };
  meta["pretrain.a"] = num(cfg.a);
  meta["pretrain.b"] = num(cfg.b);
  meta["pretrain.mu"] = num(cfg.mu);
  meta["pretrain.lr"] = num(cfg.lr);
  meta["pretrain.epochs"] = std::to_string(cfg.epochs);
  meta["pretrain.batch"] = std::to_string(cfg.batch);
  meta["pretrain.num_u"] = std::to_string(cfg.num_u);
  meta["pretrain.seed"] = std::to_string(cfg.seed);
  meta["pretrain.precision"] = cfg.use_double() ? "double" : "float";
  meta["pretrain.pairs"] = std::to_string(ex.num_pairs());
  if (!cfg.init_path.empty()) meta["pretrain.init"] = cfg.init_path;

  auto save = [&](int epoch) {
    if (cfg.out_path.empty()) return;
    meta["pretrain.epochs_done"] = std::to_string(epoch);
    save_critic(cfg.out_path, critic);
    result.checkpoint = cfg.out_path;
  };

  const auto probe_idx = probe_indices(ex, cfg.probe_n, cfg.probe_seed);
  const nn::MatrixD probe = gather_rows<double>(ex.state_action, probe_idx);
  auto measure = [&](EpochProgress& p, std::array<NtkMetrics, 2>& full,
                     std::array<nn::MatrixD, 2>& kernels) {
    for (int h = 0; h < 2; ++h) {
      kernels[std::size_t(h)] = saved_head_kernel(critic.spec, critic.q[std::size_t(h)], probe);
      full[std::size_t(h)] = ntk_metrics(kernels[std::size_t(h)]);
      p.heads[std::size_t(h)].mean_diagonal = full[std::size_t(h)].mean_diagonal;
      p.heads[std::size_t(h)].mean_abs_off_diagonal = full[std::size_t(h)].mean_abs_off_diagonal;
    }
  };

  EpochProgress p0;
  p0.epochs = cfg.epochs;
  measure(p0, result.before, result.kernel_before);
  result.after = result.before;
  result.kernel_after = result.kernel_before;
  p0.seconds = elapsed();
  result.history.push_back(p0);
  save(0);
  if (progress) progress(p0);

  // Per-head state: own minibatch order, own U draws (the paper pretrains them independently).
  const int in = critic.spec.obs_dim + critic.spec.action_dim;
  const auto p_count = Eigen::Index(critic.q[0].num_parameters());
  std::array<std::mt19937_64, 2> order_rng{std::mt19937_64(cfg.seed * 2 + 11),
                                           std::mt19937_64(cfg.seed * 2 + 12)};
  std::array<GaussianSource, 2> gauss{GaussianSource(cfg.seed * 2 + 21),
                                      GaussianSource(cfg.seed * 2 + 22)};
  std::vector<SurrogateObjective<T>> surrogate;
  std::vector<ExactObjective> exact;
  surrogate.reserve(2);
  exact.reserve(2);
  for (int h = 0; h < 2; ++h) {
    if (cfg.objective == Objective::kSurrogate)
      surrogate.emplace_back(critic.q[std::size_t(h)]);
    else if constexpr (std::is_same_v<T, double>)
      exact.emplace_back(critic.q[std::size_t(h)]);
  }
  std::vector<std::int64_t> order(std::size_t(ex.num_pairs()));
  nn::Vector<T> u(p_count), grad(p_count), step(p_count), next(p_count);
  nn::Matrix<T> x2;
  ObjectiveCoefficients coef{cfg.a, cfg.b, cfg.mu};
  const std::int64_t npairs = ex.num_pairs();

  for (int epoch = 1; epoch <= cfg.epochs; ++epoch) {
    EpochProgress prog;
    prog.epoch = epoch;
    prog.epochs = cfg.epochs;
    for (int h = 0; h < 2; ++h) {
      auto& net = critic.q[std::size_t(h)];
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), order_rng[std::size_t(h)]);
      double j_sum = 0;
      std::int64_t steps = 0;
      for (std::int64_t first = 0; first < npairs; first += cfg.batch, ++steps) {
        const std::int64_t bsz = std::min<std::int64_t>(cfg.batch, npairs - first);
        x2.resize(2 * bsz, in);
        for (std::int64_t i = 0; i < bsz; ++i) {
          const auto& pr = ex.pairs[std::size_t(order[std::size_t(first + i)])];
          x2.row(i) = ex.state_action.row(pr.first).template cast<T>();
          x2.row(bsz + i) = ex.state_action.row(pr.second).template cast<T>();
        }
        double j = 0;
        step.setZero();
        for (int k = 0; k < cfg.num_u; ++k) {
          if (cfg.objective == Objective::kSurrogate) {
            gauss[std::size_t(h)].fill(u);
            j += surrogate[std::size_t(h)].evaluate(net, x2, u, coef, grad);
          } else if constexpr (std::is_same_v<T, double>) {
            j += exact[std::size_t(h)].evaluate(net, x2, coef, grad);
          }
          step += grad;
          if (cfg.objective == Objective::kExact) break;  // deterministic: one evaluation
        }
        const int draws = cfg.objective == Objective::kExact ? 1 : cfg.num_u;
        j /= draws;
        next = net.parameters() + T(cfg.lr / draws) * step;  // gradient ascent
        const char* what = !std::isfinite(j)   ? "objective"
                           : !step.allFinite() ? "gradient"
                           : !next.allFinite() ? "parameters"
                                               : nullptr;
        if (what) {
          result.status = PretrainResult::Status::kDiverged;
          result.message =
              "Q" + std::to_string(h + 1) + " diverged at epoch " + std::to_string(epoch) +
              ", step " + std::to_string(steps + 1) + " (non-finite " + what + "); " +
              (cfg.out_path.empty() ? std::string("nothing saved")
                                    : cfg.out_path + " keeps epoch " + std::to_string(epoch - 1) +
                                          ", the last finite one") +
              ". Try a smaller lr or mu.";
          result.seconds = elapsed();
          result.config = cfg;
          return result;
        }
        net.parameters() = next;
        j_sum += j;
        ++result.steps;
        if (cancel && cancel->load()) {
          result.status = PretrainResult::Status::kCancelled;
          result.message = "cancelled during epoch " + std::to_string(epoch) +
                           (cfg.out_path.empty() ? std::string()
                                                 : "; " + cfg.out_path + " keeps epoch " +
                                                       std::to_string(epoch - 1));
          result.seconds = elapsed();
          result.config = cfg;
          return result;
        }
      }
      prog.heads[std::size_t(h)].j = steps ? j_sum / double(steps) : 0;
    }
    prog.steps = result.steps / 2;
    std::array<NtkMetrics, 2> metrics;
    std::array<nn::MatrixD, 2> kernels;
    measure(prog, metrics, kernels);
    for (int h = 0; h < 2; ++h) {
      const auto& m = metrics[std::size_t(h)];
      if (std::isfinite(m.mean_diagonal) && std::isfinite(m.mean_abs_off_diagonal)) continue;
      // Finite parameters whose NTK overflows: diverged just the same.
      result.status = PretrainResult::Status::kDiverged;
      result.message =
          "Q" + std::to_string(h + 1) + " diverged in epoch " + std::to_string(epoch) +
          " (non-finite NTK on the probe); " +
          (cfg.out_path.empty() ? std::string("nothing saved")
                                : cfg.out_path + " keeps epoch " + std::to_string(epoch - 1) +
                                      ", the last finite one") +
          ". Try a smaller lr or mu.";
      result.seconds = elapsed();
      result.config = cfg;
      return result;
    }
    result.after = metrics;
    result.kernel_after = std::move(kernels);
    prog.seconds = elapsed();
    result.history.push_back(prog);
    save(epoch);
    if (progress) progress(prog);
  }
  result.seconds = elapsed();
  result.config = cfg;
  return result;
}

}  // namespace

PretrainResult pretrain(const Experience& experience, const PretrainConfig& config,
                        const ProgressCallback& progress, const std::atomic<bool>* cancel) {
  PretrainConfig cfg = config;
  cfg.validate();
  if (experience.num_pairs() == 0)
    throw std::invalid_argument(
        "the experience has no (s, a, s', a') pairs (every episode needs two or more steps)");
  if (!cfg.task.empty() && cfg.task != experience.task)
    throw std::invalid_argument("the experience is of task '" + experience.task + "', expected '" +
                                cfg.task + "'");
  DoubleCritic<double> init;
  if (cfg.init_path.empty()) {
    CriticSpec spec;
    spec.obs_dim = experience.obs_dim;
    spec.action_dim = experience.action_dim;
    spec.hidden = cfg.hidden;
    spec.activation = cfg.activation;
    init = make_critic<double>(spec, cfg.seed);
  } else {
    init = load_critic<double>(cfg.init_path);
    if (init.spec.obs_dim != experience.obs_dim || init.spec.action_dim != experience.action_dim)
      throw std::invalid_argument(cfg.init_path + ": critic for obs " +
                                  std::to_string(init.spec.obs_dim) + " + action " +
                                  std::to_string(init.spec.action_dim) +
                                  ", the experience has obs " + std::to_string(experience.obs_dim) +
                                  " + action " + std::to_string(experience.action_dim));
    cfg.hidden = init.spec.hidden;
    cfg.activation = init.spec.activation;
    // Drop the init file's own pretraining record; this run writes its own.
    for (auto it = init.metadata.begin(); it != init.metadata.end();)
      it = it->first.rfind("pretrain.", 0) == 0 ? init.metadata.erase(it) : std::next(it);
  }
  if (cfg.task.empty()) cfg.task = experience.task;
  if (!cfg.out_path.empty()) {
    const auto dir = std::filesystem::path(cfg.out_path).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir))
      throw nn::CheckpointError(cfg.out_path + ": directory " + dir.string() + " does not exist");
  }
  return cfg.use_double() ? run<double>(experience, cfg, init, progress, cancel)
                          : run<float>(experience, cfg, init, progress, cancel);
}

nlohmann::json to_json(const NtkMetrics& m) {
  return {{"n", m.n},
          {"mean_diagonal", m.mean_diagonal},
          {"mean_abs_off_diagonal", m.mean_abs_off_diagonal},
          {"ratio", m.ratio},
          {"condition7_fraction", m.condition7_fraction},
          {"gamma", m.gamma},
          {"effective_rank", m.effective_rank},
          {"delta", m.delta}};
}

nlohmann::json to_json(const PretrainConfig& c) {
  return {{"a", c.a},
          {"b", c.b},
          {"mu", c.mu},
          {"lr", c.lr},
          {"epochs", c.epochs},
          {"batch", c.batch},
          {"num_u", c.num_u},
          {"seed", c.seed},
          {"objective", to_string(c.objective)},
          {"precision", c.use_double() ? "double" : "float"},
          {"hidden", nn::format_widths(c.hidden)},
          {"activation", nn::to_string(c.activation)},
          {"init", c.init_path},
          {"probe_n", c.probe_n},
          {"probe_seed", c.probe_seed},
          {"task", c.task},
          {"out", c.out_path}};
}

nlohmann::json to_json(const PretrainResult& r) {
  nlohmann::json history = nlohmann::json::array();
  for (const auto& p : r.history) {
    nlohmann::json heads = nlohmann::json::array();
    for (const auto& h : p.heads)
      heads.push_back({{"objective", h.j},
                       {"mean_diagonal", h.mean_diagonal},
                       {"mean_abs_off_diagonal", h.mean_abs_off_diagonal}});
    history.push_back(
        {{"epoch", p.epoch}, {"steps", p.steps}, {"seconds", p.seconds}, {"heads", heads}});
  }
  const char* status =
      r.status == PretrainResult::Status::kDone
          ? "done"
          : (r.status == PretrainResult::Status::kDiverged ? "diverged" : "cancelled");
  return {{"status", status},
          {"message", r.message},
          {"config", to_json(r.config)},
          {"pairs", r.pairs},
          {"steps", r.steps},
          {"seconds", r.seconds},
          {"checkpoint", r.checkpoint},
          {"before", {to_json(r.before[0]), to_json(r.before[1])}},
          {"after", {to_json(r.after[0]), to_json(r.after[1])}},
          {"history", history}};
}

}  // namespace ntk_sac::pretrain
