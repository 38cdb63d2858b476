#include "ntk_sac/sac/trainer.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "ntk_sac/nn/blas.h"

namespace ntk_sac::sac {
namespace fs = std::filesystem;
namespace {

constexpr const char* kEvalHeaderStart = "step,mean_return";
constexpr const char* kTrainHeader =
    "step,episode,episode_return,critic_loss,mean_q,actor_loss,alpha_loss,alpha,entropy,wall_s";

// Random-number streams of derive_seed (agent.cpp uses 0-3).
constexpr std::uint64_t kEvalStream = 4, kEpisodeStream = 5;

std::string hex(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}
double unhex(const std::string& s) { return std::strtod(s.c_str(), nullptr); }

std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

// Keeps the header and the rows of steps <= max_step: rows logged after the checkpoint of an
// interrupted run are redone by the resumed one.
void truncate_csv(const fs::path& path, std::int64_t max_step, const std::string& header) {
  std::ifstream in(path);
  std::string line, kept;
  bool first = true;
  while (std::getline(in, line)) {
    if (first) {
      kept += line + "\n";
      first = false;
      continue;
    }
    if (!line.empty() && std::stoll(line) <= max_step) kept += line + "\n";
  }
  if (first) kept = header + "\n";
  in.close();
  write_file(path, kept);
}

// Settings that may change between sessions of one run.
TrainConfig comparable(TrainConfig c) {
  c.steps = 0;
  c.threads = 0;
  c.progress_seconds = 0;
  c.out.clear();
  return c;
}

std::string differences(const TrainConfig& saved, const TrainConfig& given) {
  std::istringstream a(to_yaml(comparable(saved))), b(to_yaml(comparable(given)));
  std::string la, lb, out;
  while (std::getline(a, la) && std::getline(b, lb))
    if (la != lb) out += "\n  saved: " + la + "   given: " + lb;
  return out;
}

}  // namespace

std::optional<TrainConfig> Trainer::saved_config(const std::string& out) {
  const fs::path path = fs::path(out) / "config.yaml";
  if (!fs::exists(path)) return std::nullopt;
  return train_config_from_yaml(read_file(path));
}

std::string Trainer::checkpoint_path() const {
  return (fs::path(config_.out) / "checkpoint.safetensors").string();
}

Trainer::Trainer(TrainConfig config, std::ostream* progress)
    : config_(std::move(config)), progress_(progress) {
  config_.validate();
  tasks::TaskOptions options;
  options.action_repeat = config_.action_repeat;
  task_ = tasks::make_task(config_.task, options);  // unknown name: invalid_argument listing all
  eval_task_ = tasks::make_task(config_.task, options);

  const bool has_checkpoint = fs::exists(checkpoint_path());
  if (has_checkpoint) {
    const auto saved = saved_config(config_.out);
    if (!saved)
      throw std::invalid_argument("'" + config_.out +
                                  "' holds a checkpoint but no config.yaml; use another --out");
    const std::string diff = differences(*saved, config_);
    if (!diff.empty())
      throw std::invalid_argument("'" + config_.out +
                                  "' holds a run with other settings (only --steps and --threads "
                                  "may change on resume); use another --out:" +
                                  diff);
  }

  CriticSpec spec;
  spec.obs_dim = task_->obs_dim();
  spec.action_dim = task_->action_dim();
  spec.hidden = config_.sac.hidden;
  spec.activation = config_.sac.activation;
  if (!config_.critic_init.empty() && !has_checkpoint) {
    if (!fs::exists(config_.critic_init))
      throw std::invalid_argument("--critic-init: no file '" + config_.critic_init + "'");
    check_critic_file(config_.critic_init, spec);
  }

  const fs::path out(config_.out);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out))
    throw std::invalid_argument("cannot create output directory '" + config_.out +
                                "': " + (ec ? ec.message() : "not a directory"));
  {
    const fs::path probe = out / ".write_test";
    std::ofstream f(probe);
    f << "x";
    f.close();
    if (!f) throw std::invalid_argument("output directory '" + config_.out + "' is not writable");
    fs::remove(probe, ec);
  }

  nn::set_num_threads(config_.resolved_threads());
  agent_ = std::make_unique<SacAgent>(task_->obs_dim(), task_->action_dim(), config_.sac,
                                      config_.seed, task_->episode_length());
  obs_.resize(task_->obs_dim());
  action_.resize(task_->action_dim());
  episode_actions_.reserve(std::size_t(task_->episode_length() * task_->action_dim()));
  if (has_checkpoint)
    resume();
  else
    start_fresh();
}

Trainer::~Trainer() = default;

void Trainer::start_fresh() {
  if (!config_.critic_init.empty()) agent_->set_critic(load_critic(config_.critic_init));
  const fs::path out(config_.out);
  TrainConfig used = config_;
  used.threads = config_.resolved_threads();
  write_file(out / "config.yaml", to_yaml(used));
  std::string eval_header = kEvalHeaderStart;
  for (int j = 1; j <= config_.eval_episodes; ++j) eval_header += ",return_" + std::to_string(j);
  write_file(out / "eval.csv", eval_header + "\n");
  write_file(out / "train.csv", std::string(kTrainHeader) + "\n");
  eval_csv_.open(out / "eval.csv", std::ios::app);
  train_csv_.open(out / "train.csv", std::ios::app);
}

void Trainer::resume() {
  const nn::SafeTensors st = nn::load_safetensors(checkpoint_path());
  agent_->load(st);
  step_ = std::stoll(st.meta("trainer.step"));
  episode_ = std::stoll(st.meta("trainer.episode"));
  need_reset_ = st.meta("trainer.need_reset") == "1";
  episode_return_ = unhex(st.meta("trainer.episode_return"));
  last_episode_return_ = unhex(st.meta("trainer.last_episode_return"));
  eval_count_ = std::stoll(st.meta("trainer.eval_count"));
  last_eval_return_ = unhex(st.meta("trainer.last_eval_return"));
  last_eval_step_ = std::stoll(st.meta("trainer.last_eval_step"));
  wall_before_ = unhex(st.meta("trainer.wall_s"));
  stat_count_ = std::stoll(st.meta("trainer.stat_count"));
  actor_stat_count_ = std::stoll(st.meta("trainer.actor_stat_count"));
  st.read("trainer.stat_sums", {6}, stat_sums_);
  const std::int64_t episode_steps = std::stoll(st.meta("trainer.episode_step"));
  episode_actions_.resize(std::size_t(episode_steps * task_->action_dim()));
  if (episode_steps)
    st.read("trainer.episode_actions", {episode_steps, task_->action_dim()},
            episode_actions_.data());
  if (!need_reset_) {
    // The task's state is its episode seed and the actions taken since: replay them.
    task_->reset(derive_seed(config_.seed, kEpisodeStream, std::uint64_t(episode_)));
    for (std::int64_t t = 0; t < episode_steps; ++t)
      task_->step(Eigen::Map<const Eigen::VectorXf>(
          &episode_actions_[std::size_t(t * task_->action_dim())], task_->action_dim()));
    obs_ = task_->observation();
    const float* stored = agent_->replay().newest_observation();
    if (episode_steps && stored &&
        std::memcmp(stored, obs_.data(), sizeof(float) * std::size_t(obs_.size())) != 0)
      throw std::runtime_error(checkpoint_path() +
                               ": replaying the current episode did not reproduce its state "
                               "(a different build or task version?)");
  }
  const fs::path out(config_.out);
  std::string eval_header = kEvalHeaderStart;
  for (int j = 1; j <= config_.eval_episodes; ++j) eval_header += ",return_" + std::to_string(j);
  truncate_csv(out / "eval.csv", step_, eval_header);
  truncate_csv(out / "train.csv", step_, kTrainHeader);
  TrainConfig used = config_;
  used.threads = config_.resolved_threads();
  write_file(out / "config.yaml", to_yaml(used));
  eval_csv_.open(out / "eval.csv", std::ios::app);
  train_csv_.open(out / "train.csv", std::ios::app);
  resumed_ = true;
}

void Trainer::reset_episode() {
  task_->reset(derive_seed(config_.seed, kEpisodeStream, std::uint64_t(episode_)));
  obs_ = task_->observation();
  episode_return_ = 0;
  episode_actions_.clear();
  need_reset_ = false;
}

void Trainer::evaluate() {
  const int e = config_.eval_episodes;
  if (e == 0) return;
  std::vector<double> returns(std::size_t(e), 0.0);
  Eigen::VectorXf action(eval_task_->action_dim());
  for (int j = 0; j < e; ++j) {
    eval_task_->reset(derive_seed(config_.seed, kEvalStream, std::uint64_t(eval_count_ * e + j)));
    while (!eval_task_->episode_over()) {
      agent_->act(eval_task_->observation().data(), true, action.data());
      returns[std::size_t(j)] += eval_task_->step(action).reward;
    }
  }
  ++eval_count_;
  double mean = 0;
  for (double r : returns) mean += r / e;
  last_eval_return_ = mean;
  last_eval_step_ = step_;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%lld,%.4f", static_cast<long long>(step_), mean);
  std::string row = buf;
  for (double r : returns) {
    std::snprintf(buf, sizeof buf, ",%.4f", r);
    row += buf;
  }
  eval_csv_ << row << "\n" << std::flush;
}

void Trainer::write_train_row() {
  const double wall =
      wall_before_ +
      std::chrono::duration<double>(std::chrono::steady_clock::now() - session_start_).count();
  auto mean = [](double sum, std::int64_t n) { return n ? sum / double(n) : 0.0; };
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%lld,%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.1f",
                static_cast<long long>(step_), static_cast<long long>(episode_),
                last_episode_return_, mean(stat_sums_[0], stat_count_),
                mean(stat_sums_[1], stat_count_), mean(stat_sums_[2], actor_stat_count_),
                mean(stat_sums_[3], actor_stat_count_), mean(stat_sums_[4], stat_count_),
                mean(stat_sums_[5], actor_stat_count_), wall);
  train_csv_ << buf << "\n" << std::flush;
  for (double& s : stat_sums_) s = 0;
  stat_count_ = actor_stat_count_ = 0;
}

void Trainer::save_checkpoint() {
  nn::SafeTensors st;
  agent_->save(st);
  st.metadata["task"] = config_.task;
  st.metadata["config"] = to_yaml(config_);
  st.metadata["trainer.step"] = std::to_string(step_);
  st.metadata["trainer.episode"] = std::to_string(episode_);
  st.metadata["trainer.need_reset"] = need_reset_ ? "1" : "0";
  st.metadata["trainer.episode_return"] = hex(episode_return_);
  st.metadata["trainer.last_episode_return"] = hex(last_episode_return_);
  st.metadata["trainer.eval_count"] = std::to_string(eval_count_);
  st.metadata["trainer.last_eval_return"] = hex(last_eval_return_);
  st.metadata["trainer.last_eval_step"] = std::to_string(last_eval_step_);
  const double wall =
      wall_before_ +
      std::chrono::duration<double>(std::chrono::steady_clock::now() - session_start_).count();
  st.metadata["trainer.wall_s"] = hex(wall);
  st.metadata["trainer.stat_count"] = std::to_string(stat_count_);
  st.metadata["trainer.actor_stat_count"] = std::to_string(actor_stat_count_);
  st.add("trainer.stat_sums", {6}, stat_sums_);
  const auto a = std::int64_t(task_->action_dim());
  const auto episode_steps = std::int64_t(episode_actions_.size()) / a;
  st.metadata["trainer.episode_step"] = std::to_string(episode_steps);
  if (episode_steps) st.add("trainer.episode_actions", {episode_steps, a}, episode_actions_.data());
  nn::save_safetensors(checkpoint_path(), st);

  const std::map<std::string, std::string> extra{{"task", config_.task},
                                                 {"step", std::to_string(step_)}};
  save_critic((fs::path(config_.out) / "critic.safetensors").string(), agent_->critic(), extra);
  nn::SafeTensors actor;
  actor.metadata = extra;
  agent_->actor().add_to(actor);
  nn::save_safetensors((fs::path(config_.out) / "actor.safetensors").string(), actor);
}

void Trainer::print_progress(bool force) {
  if (!progress_) return;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_progress_).count();
  if (!force && since < config_.progress_seconds) return;
  const double rate = since > 0 ? double(step_ - last_progress_step_) / since : 0;
  const double eta = rate > 0 ? double(config_.steps - step_) / rate : 0;
  char buf[256], eval[64] = "none yet";
  if (last_eval_step_ >= 0)
    std::snprintf(eval, sizeof eval, "%.1f @ %lld", last_eval_return_,
                  static_cast<long long>(last_eval_step_));
  std::snprintf(buf, sizeof buf,
                "step %lld/%lld  %.0f steps/s  episodes %lld (last return %.1f)  eval %s  ETA "
                "%dh%02dm%02ds",
                static_cast<long long>(step_), static_cast<long long>(config_.steps), rate,
                static_cast<long long>(episode_), last_episode_return_, eval, int(eta) / 3600,
                int(eta) / 60 % 60, int(eta) % 60);
  *progress_ << buf << std::endl;
  last_progress_ = now;
  last_progress_step_ = step_;
}

Trainer::Outcome Trainer::run(const std::atomic<bool>* stop, std::int64_t stop_at) {
  session_start_ = last_progress_ = std::chrono::steady_clock::now();
  last_progress_step_ = step_;
  const int a = task_->action_dim();
  Eigen::VectorXf next_obs(task_->obs_dim());
  UpdateStats stats;
  while (step_ < config_.steps) {
    if (need_reset_) reset_episode();
    // pytorch_sac's order: choose the action, update, then step the environment.
    agent_->explore(obs_.data(), step_, action_.data());
    if (agent_->update(step_, &stats)) {
      stat_sums_[0] += stats.critic_loss;
      stat_sums_[1] += stats.mean_q;
      stat_sums_[4] += stats.alpha;
      ++stat_count_;
      if (stats.actor_updated) {
        stat_sums_[2] += stats.actor_loss;
        stat_sums_[3] += stats.alpha_loss;
        stat_sums_[5] += stats.entropy;
        ++actor_stat_count_;
      }
    }
    const tasks::StepResult result = task_->step(action_);
    next_obs = task_->observation();
    // An unstable simulation's last transition is not physics: dropped. Time limits bootstrap.
    if (!result.unstable)
      agent_->observe(obs_.data(), action_.data(), float(result.reward), next_obs.data(),
                      result.terminal);
    episode_actions_.insert(episode_actions_.end(), action_.data(), action_.data() + a);
    episode_return_ += result.reward;
    obs_ = next_obs;
    ++step_;
    if (result.episode_over()) {
      last_episode_return_ = episode_return_;
      ++episode_;
      need_reset_ = true;
    }
    if (step_ % config_.log_every == 0) write_train_row();
    if (step_ % config_.eval_every == 0 || step_ == config_.steps) evaluate();
    const bool interrupted = (stop && stop->load()) || step_ == stop_at;
    if (step_ % config_.checkpoint_every == 0 || step_ == config_.steps || interrupted)
      save_checkpoint();
    print_progress(step_ == config_.steps);
    if (interrupted && step_ < config_.steps) return Outcome::kInterrupted;
  }
  return Outcome::kCompleted;
}

}  // namespace ntk_sac::sac
