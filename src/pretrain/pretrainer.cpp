#include "ntk_sac/pretrain/pretrainer.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "ntk_sac/pretrain/objective.h"
#include "ntk_sac/pretrain/pixel_critic.h"
#include "ntk_sac/support/files.h"
#include "ntk_sac/tasks/task.h"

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

namespace {
constexpr std::uint64_t kMaxPresetBytes = 1 << 20;  // a preset is a few lines
}  // namespace

bool apply_task_preset(const std::string& task, PretrainConfig& config,
                       const std::string& config_dir) {
  if (!tasks::is_task_name(task))
    throw std::invalid_argument("'" + task + "' is not a task name (" + tasks::kTaskNameRule + ")");
  const std::string dir = config_dir.empty() ? config_directory() : config_dir;
  const std::string path = dir + "/tasks/" + task + ".yaml";
  if (!std::filesystem::exists(path)) return false;
  std::string text;
  try {
    text = support::read_regular_file(path, kMaxPresetBytes);
  } catch (const support::FileError& e) {
    throw std::invalid_argument(e.what());
  }
  apply_preset_text(text, path, config);
  return true;
}

void apply_preset_text(const std::string& text, const std::string& path, PretrainConfig& config) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
  const YAML::Node p = root.IsMap() && root["pretrain"] ? root["pretrain"] : root;
  if (p.IsNull()) return;  // an empty preset
  if (!p.IsMap()) throw std::invalid_argument(path + ": not a mapping of pretraining settings");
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
}

bool resolve_hyperparameters(const std::string& task, const ExplicitHyperparameters& given,
                             PretrainConfig& config, bool use_preset,
                             const std::string& config_dir) {
  const PretrainConfig defaults;
  config.a = defaults.a;
  config.b = defaults.b;
  config.mu = defaults.mu;
  config.lr = defaults.lr;
  config.epochs = defaults.epochs;
  config.batch = defaults.batch;
  config.num_u = defaults.num_u;
  const bool preset = use_preset && apply_task_preset(task, config, config_dir);
  config.a = given.a.value_or(config.a);
  config.b = given.b.value_or(config.b);
  config.mu = given.mu.value_or(config.mu);
  config.lr = given.lr.value_or(config.lr);
  config.epochs = given.epochs.value_or(config.epochs);
  config.batch = given.batch.value_or(config.batch);
  config.num_u = given.num_u.value_or(config.num_u);
  return preset;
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

// A kernel this many times larger than at the start is a diverged run, not a pretrained one: the
// settings measured to condition the kernel grow its mean diagonal about 100 times at most.
constexpr double kDivergedGrowth = 1e6;

// What a stopped run's checkpoint holds, for its message.
std::string kept(const PretrainConfig& cfg, int epoch) {
  if (cfg.out_path.empty()) return "nothing saved";
  return cfg.out_path + " keeps epoch " + std::to_string(epoch - 1) + ", the last one before";
}

std::string diverged_message(int head, int epoch, const std::string& where,
                             const PretrainConfig& cfg) {
  return "Q" + std::to_string(head + 1) + " diverged " + where + "; " + kept(cfg, epoch) +
         ". Try a smaller lr or mu.";
}

// The pretraining record written into the checkpoint's metadata.
void record_config(const Experience& ex, const PretrainConfig& cfg,
                   std::map<std::string, std::string>& meta) {
  for (const auto& kv : cfg.metadata) meta[kv.first] = kv.second;
  auto num = [](double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  };
  meta["task"] = ex.task;
  meta["pretrain.objective"] = to_string(cfg.objective);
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
}

// What both runs share: the epoch loop with the NTK measured on the probe after each epoch, the
// checks that stop a diverged run, cancellation, the record of each epoch and its checkpoint.
// A run supplies one epoch of SGD ascent, the NTK of both heads and the saving of its critic.
class EpochLoop {
 public:
  EpochLoop(const PretrainConfig& cfg, const ProgressCallback& progress,
            const std::atomic<bool>* cancel)
      : cfg_(cfg), progress_(progress), cancel_(cancel) {}
  virtual ~EpochLoop() = default;

  PretrainResult run() {
    EpochProgress p0;
    p0.epochs = cfg_.epochs;
    measure(p0, result_.before, result_.kernel_before);
    result_.after = result_.before;
    result_.kernel_after = result_.kernel_before;
    end_epoch(p0);
    for (int epoch = 1; epoch <= cfg_.epochs; ++epoch) {
      EpochProgress prog;
      prog.epoch = epoch;
      prog.epochs = cfg_.epochs;
      if (!train_epoch(epoch, prog)) return finish();
      prog.steps = result_.steps_per_head;
      std::array<NtkMetrics, 2> metrics;
      std::array<nn::MatrixD, 2> kernels;
      measure(prog, metrics, kernels);
      for (int h = 0; h < 2; ++h) {
        const auto& m = metrics[std::size_t(h)];
        const double growth = m.mean_diagonal / result_.before[std::size_t(h)].mean_diagonal;
        if (std::isfinite(m.mean_diagonal) && std::isfinite(m.mean_abs_off_diagonal) &&
            !(growth > kDivergedGrowth))
          continue;
        // Finite parameters whose NTK overflows, or grows so far that the step size has blown
        // the network up (ReLU units then die and J_SUR's gradient vanishes: nothing would flag
        // it later): diverged just the same.
        std::ostringstream why;
        why << "in epoch " << epoch;
        if (std::isfinite(m.mean_diagonal) && std::isfinite(m.mean_abs_off_diagonal))
          why << " (the NTK's mean diagonal on the probe grew " << growth << " times, over "
              << kDivergedGrowth << ")";
        else
          why << " (non-finite NTK on the probe)";
        return stop(PretrainResult::Status::kDiverged, diverged_message(h, epoch, why.str(), cfg_));
      }
      result_.after = metrics;
      result_.kernel_after = std::move(kernels);
      end_epoch(prog);
    }
    return finish();
  }

 protected:
  // One epoch of SGD ascent, progress.heads[h].j its mean objective; false if the run has to
  // stop (diverged(), cancelled()).
  virtual bool train_epoch(int epoch, EpochProgress& progress) = 0;
  // The NTK of both heads on the probe, as saved (float32), so it equals `ntk_sac ntk` on the
  // file.
  virtual std::array<nn::MatrixD, 2> head_kernels() = 0;
  // Writes the critic, with the number of epochs done in its metadata, to cfg_.out_path.
  virtual void save(int epochs_done) = 0;

  // Both heads' kernels and metrics, the latter also into p's head statistics.
  void measure(EpochProgress& p, std::array<NtkMetrics, 2>& full,
               std::array<nn::MatrixD, 2>& kernels) {
    kernels = head_kernels();
    for (std::size_t h = 0; h < 2; ++h) {
      full[h] = ntk_metrics(kernels[h]);
      p.heads[h].mean_diagonal = full[h].mean_diagonal;
      p.heads[h].mean_abs_off_diagonal = full[h].mean_abs_off_diagonal;
    }
  }

  // A step of head h whose objective, gradient or parameters are not finite (`what`): stops.
  void diverged(int h, int epoch, std::int64_t step, const char* what) {
    stop(PretrainResult::Status::kDiverged,
         diverged_message(h, epoch,
                          "at epoch " + std::to_string(epoch) + ", step " + std::to_string(step) +
                              " (non-finite " + what + ")",
                          cfg_));
  }
  // True (and stopped) once the caller's flag is set.
  bool cancelled(int epoch) {
    if (!cancel_ || !cancel_->load()) return false;
    stop(PretrainResult::Status::kCancelled,
         "cancelled during epoch " + std::to_string(epoch) +
             (cfg_.out_path.empty()
                  ? std::string()
                  : "; " + cfg_.out_path + " keeps epoch " + std::to_string(epoch - 1)));
    return true;
  }

  const PretrainConfig& cfg_;
  PretrainResult result_;

 private:
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

  // Records, saves and reports a finished epoch (0: the initial critic).
  void end_epoch(EpochProgress& p) {
    p.seconds = elapsed();
    result_.history.push_back(p);
    if (!cfg_.out_path.empty()) {
      save(p.epoch);
      result_.checkpoint = cfg_.out_path;
    }
    if (progress_) progress_(p);
  }

  PretrainResult stop(PretrainResult::Status status, std::string message) {
    result_.status = status;
    result_.message = std::move(message);
    return finish();
  }

  PretrainResult finish() {
    result_.seconds = elapsed();
    result_.config = cfg_;
    return result_;
  }

  const Clock::time_point start_ = Clock::now();
  const ProgressCallback& progress_;
  const std::atomic<bool>* cancel_;
};

// Algorithm 1 on a state critic in precision T: both heads, each on its own minibatch order and
// U draws, epoch by epoch.
template <typename T>
class Run final : public EpochLoop {
 public:
  Run(const Experience& ex, const PretrainConfig& cfg, const DoubleCritic<double>& init,
      const ProgressCallback& progress, const std::atomic<bool>* cancel)
      : EpochLoop(cfg, progress, cancel),
        ex_(ex),
        probe_(
            gather_rows<double>(ex.state_action, probe_indices(ex, cfg.probe_n, cfg.probe_seed))),
        // Per head: own minibatch order, own U draws (the paper pretrains them independently).
        order_rng_{std::mt19937_64(cfg.seed * 2 + 11), std::mt19937_64(cfg.seed * 2 + 12)},
        gauss_{GaussianSource(cfg.seed * 2 + 21), GaussianSource(cfg.seed * 2 + 22)} {
    critic_.spec = init.spec;
    critic_.metadata = init.metadata;
    for (std::size_t h = 0; h < 2; ++h) {
      critic_.q[h] = nn::make_mlp<T>(init.spec.mlp());
      critic_.q[h].copy_parameters_from(init.q[h]);
    }
    record_config(ex, cfg, critic_.metadata);
    surrogate_.reserve(2);
    exact_.reserve(2);
    for (std::size_t h = 0; h < 2; ++h) {
      if (cfg.objective == Objective::kSurrogate)
        surrogate_.emplace_back(critic_.q[h]);
      else if constexpr (std::is_same_v<T, double>)
        exact_.emplace_back(critic_.q[h]);
    }
    const auto p_count = Eigen::Index(critic_.q[0].num_parameters());
    u_.resize(p_count);
    grad_.resize(p_count);
    step_.resize(p_count);
    next_.resize(p_count);
    order_.resize(std::size_t(ex.num_pairs()));
    result_.pairs = ex.num_pairs();
    result_.probe = describe_probe(ex, cfg.probe_n, cfg.probe_seed);
  }

 private:
  bool train_epoch(int epoch, EpochProgress& progress) override {
    for (int h = 0; h < 2; ++h)
      if (!train_head(h, epoch, progress.heads[std::size_t(h)])) return false;
    return true;
  }

  std::array<nn::MatrixD, 2> head_kernels() override {
    return {saved_head_kernel(critic_.spec, critic_.q[0], probe_),
            saved_head_kernel(critic_.spec, critic_.q[1], probe_)};
  }

  void save(int epochs_done) override {
    critic_.metadata["pretrain.epochs_done"] = std::to_string(epochs_done);
    save_critic(cfg_.out_path, critic_);
  }

  // One epoch of SGD ascent on head h.
  bool train_head(int h, int epoch, HeadStats& stats) {
    auto& net = critic_.q[std::size_t(h)];
    std::iota(order_.begin(), order_.end(), 0);
    std::shuffle(order_.begin(), order_.end(), order_rng_[std::size_t(h)]);
    const std::int64_t npairs = ex_.num_pairs();
    double j_sum = 0;
    std::int64_t steps = 0;
    for (std::int64_t first = 0; first < npairs; first += cfg_.batch, ++steps) {
      gather_batch(first, std::min<std::int64_t>(cfg_.batch, npairs - first));
      const double j = ascent_direction(h);
      const int draws = cfg_.objective == Objective::kExact ? 1 : cfg_.num_u;
      next_ = net.parameters() + T(cfg_.lr / draws) * step_;  // gradient ascent
      const char* what = !std::isfinite(j)    ? "objective"
                         : !step_.allFinite() ? "gradient"
                         : !next_.allFinite() ? "parameters"
                                              : nullptr;
      if (what) {
        diverged(h, epoch, steps + 1, what);
        return false;
      }
      net.parameters() = next_;
      j_sum += j;
      ++result_.steps;
      if (cancelled(epoch)) return false;
    }
    stats.j = steps ? j_sum / double(steps) : 0;
    if (h == 1) result_.steps_per_head += steps;
    return true;
  }

  // x2 = [x; x'] of the pairs order_[first, first + size).
  void gather_batch(std::int64_t first, std::int64_t size) {
    const int in = critic_.spec.obs_dim + critic_.spec.action_dim;
    x2_.resize(2 * size, in);
    for (std::int64_t i = 0; i < size; ++i) {
      const auto& pr = ex_.pairs[std::size_t(order_[std::size_t(first + i)])];
      x2_.row(i) = ex_.state_action.row(pr.first).template cast<T>();
      x2_.row(size + i) = ex_.state_action.row(pr.second).template cast<T>();
    }
  }

  // Sums the objective's gradient over num_u draws of U (one exact evaluation) into step_;
  // returns the mean objective.
  double ascent_direction(int h) {
    auto& net = critic_.q[std::size_t(h)];
    const ObjectiveCoefficients coef{cfg_.a, cfg_.b, cfg_.mu};
    step_.setZero();
    if (cfg_.objective == Objective::kExact) {
      double j = 0;
      if constexpr (std::is_same_v<T, double>) {
        j = exact_[std::size_t(h)].evaluate(net, x2_, coef, grad_);
        step_ += grad_;
      }
      return j;
    }
    double j = 0;
    for (int k = 0; k < cfg_.num_u; ++k) {
      gauss_[std::size_t(h)].fill(u_);
      net.zero_frozen(u_);  // U spans the trained parameters (not RFF's W)
      j += surrogate_[std::size_t(h)].evaluate(net, x2_, u_, coef, grad_);
      step_ += grad_;
    }
    return j / cfg_.num_u;
  }

  const Experience& ex_;
  const nn::MatrixD probe_;
  DoubleCritic<T> critic_;
  std::array<std::mt19937_64, 2> order_rng_;
  std::array<GaussianSource, 2> gauss_;
  std::vector<SurrogateObjective<T>> surrogate_;
  std::vector<ExactObjective> exact_;
  std::vector<std::int64_t> order_;
  nn::Vector<T> u_, grad_, step_, next_;
  nn::Matrix<T> x2_;
};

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
    if (is_pixel_critic_file(cfg.init_path))
      throw std::invalid_argument(cfg.init_path +
                                  ": a pixel critic (encoder + MLP); it pretrains on a pixel bag "
                                  "(with ntk_sac/Frame frames), this experience has states only");
    try {  // a bad init file is bad input, refused before any work like the other options
      init = load_critic<double>(cfg.init_path);
    } catch (const nn::CheckpointError& e) {
      throw std::invalid_argument(e.what());
    }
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
  return cfg.use_double() ? Run<double>(experience, cfg, init, progress, cancel).run()
                          : Run<float>(experience, cfg, init, progress, cancel).run();
}

// ---- Pixel critics -------------------------------------------------------------------------

namespace {

// Algorithm 1 on a pixel critic in precision T: one step of both heads per minibatch.
template <typename T>
class PixelRun final : public EpochLoop {
 public:
  PixelRun(const PixelExperience& ex, const PretrainConfig& cfg, const PixelCritic<float>& init,
           const ProgressCallback& progress, const std::atomic<bool>* cancel)
      : EpochLoop(cfg, progress, cancel),
        ex_(ex),
        critic_(init.spec()),
        objective_(init.spec()),
        probe_rows_(probe_indices(ex.states, cfg.probe_n, cfg.probe_seed)),
        order_rng_(cfg.seed * 2 + 11),
        gauss_(cfg.seed * 2 + 21) {
    critic_.parameters() = init.parameters().template cast<T>();
    critic_.metadata = init.metadata;
    record_config(ex.states, cfg, critic_.metadata);
    critic_.metadata["pretrain.parameters"] = "all (encoder included)";
    gather(probe_rows_, {}, probe_obs_, probe_action_);
    const auto p = Eigen::Index(critic_.num_parameters());
    u_.resize(p);
    grad_.resize(p);
    step_.resize(p);
    next_.resize(p);
    order_.resize(std::size_t(ex.states.num_pairs()));
    result_.pairs = ex.states.num_pairs();
    result_.probe = describe_probe(ex.states, cfg.probe_n, cfg.probe_seed);
  }

 private:
  // Rows `first` (and, if given, `second`: the batch [x; x']) as frame stacks and actions.
  void gather(const std::vector<std::int64_t>& first, const std::vector<std::int64_t>& second,
              nn::Matrix<T>& obs, nn::Matrix<T>& action) const {
    const auto n = Eigen::Index(first.size() + second.size());
    obs.resize(n, ex_.observation_size());
    action.resize(n, ex_.states.action_dim);
    Eigen::Index r = 0;
    for (const auto* rows : {&first, &second})
      for (const std::int64_t row : *rows) {
        ex_.observation(row, obs.row(r).data());
        action.row(r) =
            ex_.states.state_action.row(row).tail(ex_.states.action_dim).template cast<T>();
        ++r;
      }
  }

  std::array<nn::MatrixD, 2> head_kernels() override {
    PixelCritic<float> saved(critic_.spec());
    saved.parameters() = critic_.parameters().template cast<float>();
    const nn::MatrixF obs = probe_obs_.template cast<float>();
    const nn::MatrixF action = probe_action_.template cast<float>();
    return {pixel_ntk(saved, 0, obs, action), pixel_ntk(saved, 1, obs, action)};
  }

  void save(int epochs_done) override {
    critic_.metadata["pretrain.epochs_done"] = std::to_string(epochs_done);
    save_pixel_critic(cfg_.out_path, critic_);
  }

  // One step of both heads per minibatch (they share the encoder).
  bool train_epoch(int epoch, EpochProgress& prog) override {
    std::iota(order_.begin(), order_.end(), 0);
    std::shuffle(order_.begin(), order_.end(), order_rng_);
    const std::int64_t npairs = ex_.states.num_pairs();
    const ObjectiveCoefficients coef{cfg_.a, cfg_.b, cfg_.mu};
    std::array<double, 2> j_sum{0, 0};
    std::int64_t steps = 0;
    for (std::int64_t first = 0; first < npairs; first += cfg_.batch, ++steps) {
      const std::int64_t size = std::min<std::int64_t>(cfg_.batch, npairs - first);
      rows_.clear();
      next_rows_.clear();
      for (std::int64_t i = 0; i < size; ++i) {
        const auto& pr = ex_.states.pairs[std::size_t(order_[std::size_t(first + i)])];
        rows_.push_back(pr.first);
        next_rows_.push_back(pr.second);
      }
      gather(rows_, next_rows_, obs2_, action2_);
      step_.setZero();
      std::array<double, 2> j{0, 0};
      for (int k = 0; k < cfg_.num_u; ++k) {
        gauss_.fill(u_);
        const auto jk = objective_.evaluate(critic_, obs2_, action2_, u_, coef, grad_);
        j[0] += jk[0] / cfg_.num_u;
        j[1] += jk[1] / cfg_.num_u;
        step_ += grad_;
      }
      next_ = critic_.parameters() + T(cfg_.lr / cfg_.num_u) * step_;  // gradient ascent
      const int bad = !std::isfinite(j[0]) ? 0 : (!std::isfinite(j[1]) ? 1 : -1);
      const char* what = bad >= 0             ? "objective"
                         : !step_.allFinite() ? "gradient"
                         : !next_.allFinite() ? "parameters"
                                              : nullptr;
      if (what) {
        diverged(std::max(bad, 0), epoch, steps + 1, what);
        return false;
      }
      critic_.parameters() = next_;
      j_sum[0] += j[0];
      j_sum[1] += j[1];
      ++result_.steps;
      if (cancelled(epoch)) return false;
    }
    for (std::size_t h = 0; h < 2; ++h) prog.heads[h].j = steps ? j_sum[h] / double(steps) : 0;
    result_.steps_per_head += steps;
    return true;
  }

  const PixelExperience& ex_;
  PixelCritic<T> critic_;
  PixelSurrogateObjective<T> objective_;
  const std::vector<std::int64_t> probe_rows_;
  nn::Matrix<T> probe_obs_, probe_action_;
  std::mt19937_64 order_rng_;
  GaussianSource gauss_;
  std::vector<std::int64_t> order_, rows_, next_rows_;
  nn::Vector<T> u_, grad_, step_, next_;
  nn::Matrix<T> obs2_, action2_;
};

}  // namespace

PretrainResult pretrain_pixels(const PixelExperience& experience, const PretrainConfig& config,
                               const ProgressCallback& progress, const std::atomic<bool>* cancel) {
  PretrainConfig cfg = config;
  cfg.validate();
  const Experience& states = experience.states;
  if (cfg.objective != Objective::kSurrogate)
    throw std::invalid_argument(
        "a pixel critic pretrains with the surrogate objective only (the exact one is batched for "
        "MLPs)");
  if (cfg.activation != nn::ActivationKind::kReLU)
    throw std::invalid_argument("a pixel critic's Q trunks are ReLU MLPs (SAC-AE's), not " +
                                nn::to_string(cfg.activation));
  if (states.num_pairs() == 0)
    throw std::invalid_argument(
        "the experience has no (s, a, s', a') pairs (every episode needs two or more steps)");
  if (!cfg.task.empty() && cfg.task != states.task)
    throw std::invalid_argument("the experience is of task '" + states.task + "', expected '" +
                                cfg.task + "'");
  PixelCriticSpec spec;
  spec.action_dim = states.action_dim;
  spec.image_size = experience.frame.height;
  spec.frame_stack = experience.frame_stack;
  spec.hidden = cfg.hidden;
  std::unique_ptr<PixelCritic<float>> init;
  if (cfg.init_path.empty()) {
    init = make_pixel_critic<float>(spec, cfg.seed);
  } else {
    try {  // a bad init file is bad input, refused before any work
      init = load_pixel_critic<float>(cfg.init_path);
    } catch (const nn::CheckpointError& e) {
      throw std::invalid_argument(e.what());
    }
    const PixelCriticSpec& s = init->spec();
    if (s.action_dim != spec.action_dim || s.image_size != spec.image_size ||
        s.frame_stack != spec.frame_stack)
      throw std::invalid_argument(
          cfg.init_path + ": pixel critic for " + std::to_string(s.frame_stack) + " frames of " +
          std::to_string(s.image_size) + "x" + std::to_string(s.image_size) + " and action " +
          std::to_string(s.action_dim) + ", the experience has " +
          std::to_string(spec.frame_stack) + " of " + std::to_string(spec.image_size) + "x" +
          std::to_string(spec.image_size) + " and action " + std::to_string(spec.action_dim));
    cfg.hidden = s.hidden;
    for (auto it = init->metadata.begin(); it != init->metadata.end();)
      it = it->first.rfind("pretrain.", 0) == 0 ? init->metadata.erase(it) : std::next(it);
  }
  if (cfg.task.empty()) cfg.task = states.task;
  if (!cfg.out_path.empty()) {
    const auto dir = std::filesystem::path(cfg.out_path).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir))
      throw nn::CheckpointError(cfg.out_path + ": directory " + dir.string() + " does not exist");
  }
  return cfg.use_double() ? PixelRun<double>(experience, cfg, *init, progress, cancel).run()
                          : PixelRun<float>(experience, cfg, *init, progress, cancel).run();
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
          {"probe", r.probe},
          {"steps", r.steps},
          {"steps_per_head", r.steps_per_head},
          {"seconds", r.seconds},
          {"checkpoint", r.checkpoint},
          {"before", {to_json(r.before[0]), to_json(r.before[1])}},
          {"after", {to_json(r.after[0]), to_json(r.after[1])}},
          {"history", history}};
}

}  // namespace ntk_sac::pretrain
