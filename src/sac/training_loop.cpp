#include "ntk_sac/sac/training_loop.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/sac/settings.h"
#include "ntk_sac/support/atomic_file.h"
#include "ntk_sac/support/duration.h"
#include "ntk_sac/support/files.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::sac {
namespace fs = std::filesystem;
namespace {

constexpr const char* kTrainHeader =
    "step,episode,episode_return,critic_loss,mean_q,actor_loss,alpha_loss,alpha,entropy";
constexpr const char* kEpisodesHeader = "episode,step,return,length,eval,wall_s";

std::string eval_header(int episodes) {
  std::string header = "step,mean_return";
  for (int j = 1; j <= episodes; ++j) header += ",return_" + std::to_string(j);
  return header;
}

// Doubles in checkpoint metadata as hexadecimal floats: exact.
std::string hex(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}
double unhex(const std::string& key, const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v))
    throw nn::CheckpointError(key + " = '" + s + "' is not a finite number");
  return v;
}
std::int64_t integer(const std::string& key, const std::string& s, std::int64_t lo,
                     std::int64_t hi) {
  std::int64_t v = 0;
  std::istringstream in(s);
  if (!(in >> v) || !in.eof() || v < lo || v > hi)
    throw nn::CheckpointError(key + " = '" + s + "' is not an integer in [" + std::to_string(lo) +
                              ", " + std::to_string(hi) + "]");
  return v;
}

// Whole files are written next to their place and renamed: a reader never sees half a file.
void write_file(const fs::path& path, const std::string& text) {
  support::write_file_atomically(path.string(), text);
}

// The checkpoint and the two network files it comes with are staged under these names, then
// renamed together: a failed save leaves all three as they were.
constexpr const char* kStaged = ".next";
const char* const kCheckpointFiles[] = {"critic.safetensors", "actor.safetensors",
                                        "checkpoint.safetensors"};

// A row the run wrote: as many numbers as the header has columns, the first a count that never
// decreases, the step (column `step_column`) at most the checkpoint's.
std::string row_problem(const std::string& line, std::size_t columns, std::size_t step_column,
                        std::int64_t max_step, std::int64_t& first) {
  std::vector<double> values;
  const char* p = line.c_str();
  while (true) {
    char* end = nullptr;
    values.push_back(std::strtod(p, &end));
    if (end == p || (*end != ',' && *end != '\0')) return "is not numbers";
    if (*end == '\0') break;
    p = end + 1;
  }
  if (values.size() != columns)
    return "has " + std::to_string(values.size()) + " columns, the header " +
           std::to_string(columns);
  for (std::size_t c : {std::size_t(0), step_column})
    if (!(values[c] >= 0 && values[c] <= double(std::int64_t(1) << 53) &&
          values[c] == std::floor(values[c])))
      return "has a count that is not a whole number >= 0";
  if (values[0] < double(first)) return "counts backwards";
  first = std::int64_t(values[0]);
  if (values[step_column] > double(max_step))
    return "is at step " + std::to_string(std::int64_t(values[step_column])) +
           ", after the checkpoint's " + std::to_string(max_step);
  return {};
}

// Keeps the header and the first `rows` rows, each checked: rows written after the checkpoint of
// an interrupted run are redone by the resumed one; a missing, cut or edited file stops the
// resume (it would continue a different history).
void keep_rows(const fs::path& path, std::int64_t rows, const std::string& header,
               std::size_t step_column, std::int64_t max_step) {
  const std::string where = "run directory: " + path.string();
  const std::string advice = "; the run cannot be resumed from it (use another out)";
  if (!fs::exists(path)) throw std::invalid_argument(where + " is missing" + advice);
  std::istringstream in;
  try {
    in.str(support::read_regular_file(path.string()));
  } catch (const support::FileError& e) {
    throw std::invalid_argument("run directory: " + std::string(e.what()) + advice);
  }
  std::string line, kept;
  if (!std::getline(in, line) || line != header)
    throw std::invalid_argument(where + " does not start with '" + header + "'" + advice);
  kept = header + "\n";
  const std::size_t columns = std::size_t(std::count(header.begin(), header.end(), ',')) + 1;
  std::int64_t n = 0, first = 0;
  while (n < rows && std::getline(in, line)) {
    ++n;
    if (in.eof())  // the last line has no newline: cut while written
      throw std::invalid_argument(where + " row " + std::to_string(n) + " ('" + line.substr(0, 80) +
                                  "') is cut short" + advice);
    const std::string problem = row_problem(line, columns, step_column, max_step, first);
    if (!problem.empty())
      throw std::invalid_argument(where + " row " + std::to_string(n) + " ('" + line.substr(0, 80) +
                                  "') " + problem + advice);
    kept += line + "\n";
  }
  if (n < rows)
    throw std::invalid_argument(where + " has " + std::to_string(n) +
                                " rows, its checkpoint counts " + std::to_string(rows) + advice);
  write_file(path, kept);
}

// Settings that may change between sessions of one run are left out of the comparison.
std::string differences(const TrainConfig& saved, const TrainConfig& given) {
  std::string out;
  for (const Setting& s : train_settings()) {
    if (s.resumable) continue;
    const std::string a = s.get(saved), b = s.get(given);
    if (a != b) out += "\n  " + s.name + ": saved " + a + ", given " + b;
  }
  return out;
}

void append_row(std::ofstream& csv, const char* row, const std::string& out, const char* name) {
  if (!csv.is_open()) return;
  errno = 0;
  csv << row << "\n" << std::flush;
  if (!csv)
    throw support::WriteError("cannot append to " + (fs::path(out) / name).string() + ": " +
                              (errno ? std::strerror(errno) : "write failed"));
}

std::string format_row(std::initializer_list<double> values, const char* format = "%.6g") {
  std::string row;
  char buf[64];
  for (double v : values) {
    std::snprintf(buf, sizeof buf, format, v);
    row += (row.empty() ? "" : ",") + std::string(buf);
  }
  return row;
}

}  // namespace

double EvalRecord::mean() const {
  double m = 0;
  for (double r : returns) m += r / double(returns.size());
  return m;
}

std::optional<TrainConfig> TrainingLoop::saved_config(const std::string& out) {
  if (out.empty()) return std::nullopt;
  const fs::path path = fs::path(out) / "config.yaml";
  if (!fs::exists(path)) return std::nullopt;
  return train_config_from_yaml(support::read_regular_file(path.string()));
}

std::string TrainingLoop::checkpoint_path() const {
  return (fs::path(config_.out) / "checkpoint.safetensors").string();
}

std::uint64_t TrainingLoop::episode_seed() const {
  return tasks::episode_seed(config_.seed, std::uint64_t(episode_));
}

TrainingLoop::TrainingLoop(TrainConfig config, TaskShape shape, std::ostream* progress)
    : config_(std::move(config)), shape_(std::move(shape)), progress_(progress) {
  files_ = !config_.out.empty();
  if (!config_.task.empty()) {  // config.yaml records the numbers
    resolve_fourier_scales(config_);
    resolve_action_repeat(config_);
  }
  config_.validate();
  if (shape_.name != config_.task)
    throw std::invalid_argument("task: the settings name " + config_.task +
                                " but the environment is " + shape_.name);
  if (shape_.action_repeat != config_.action_repeat)
    throw std::invalid_argument(
        "action_repeat: the settings give " + std::to_string(config_.action_repeat) +
        " but the environment repeats actions " + std::to_string(shape_.action_repeat) + " times");
  if (config_.pixels && shape_.image_size != config_.pixel.image_size)
    throw std::invalid_argument("image_size: the settings give " +
                                std::to_string(config_.pixel.image_size) +
                                " but the environment's frames are " +
                                std::to_string(shape_.image_size) + " pixels a side");
  const bool has_checkpoint = files_ && fs::exists(checkpoint_path());

  const CriticSpec spec = make_critic_spec(shape_.obs_dim, shape_.action_dim, config_.sac);
  if (!config_.critic_init.empty() && !has_checkpoint) {
    if (!fs::is_regular_file(config_.critic_init))
      throw std::invalid_argument("critic_init: no file '" + config_.critic_init + "'");
    if (!config_.pixels) check_critic_file(config_.critic_init, spec);
  }

  nn::set_num_threads(config_.resolved_threads());
  if (config_.pixels) {
    auto pixel =
        std::make_unique<PixelLoopAgent>(shape_.action_dim, config_.pixel_agent(), config_.seed);
    // A pixel critic file (pretrained on a pixel bag) is checked by loading it into the agent,
    // before the run directory is touched; a resumed run then takes its checkpoint's instead.
    if (!config_.critic_init.empty() && !has_checkpoint)
      pixel->agent().load_critic(nn::load_safetensors(config_.critic_init));
    pixel_ = pixel.get();
    agent_ = std::move(pixel);
  } else {
    auto state = std::make_unique<StateLoopAgent>(shape_.obs_dim, shape_.action_dim, config_.sac,
                                                  config_.seed, shape_.episode_length);
    state_ = state.get();
    agent_ = std::move(state);
  }
  if (files_) check_run_directory(has_checkpoint);
  action_.resize(shape_.action_dim);
  last_obs_.resize(observation_size());
  episode_actions_.reserve(std::size_t(shape_.episode_length) * action_size());
  next_eval_ = config_.eval_every;
  next_checkpoint_ = config_.checkpoint_every;
  session_start_ = last_progress_ = last_row_time_ = std::chrono::steady_clock::now();
  if (has_checkpoint) {
    resume();
  } else {
    start_fresh();
  }
  last_progress_step_ = step_;  // a resumed run's rates count its steps since this start only
  last_progress_updates_ = updates_;
}

TrainingLoop::~TrainingLoop() = default;

SacAgent& TrainingLoop::agent() {
  if (!state_) throw std::logic_error("training loop: a pixel run has no state agent");
  return state_->agent();
}

std::size_t TrainingLoop::observation_size() const {
  return config_.pixels ? std::size_t(3) * std::size_t(shape_.image_size * shape_.image_size)
                        : std::size_t(shape_.obs_dim);
}

void TrainingLoop::keep_observation(const EnvStep& s) {
  if (config_.pixels) {
    std::copy(s.frame, s.frame + last_obs_.size(), last_obs_.data());  // bytes as exact floats
  } else {
    std::copy(s.observation, s.observation + last_obs_.size(), last_obs_.data());
  }
}

bool TrainingLoop::same_observation(const EnvStep& s, const std::vector<float>& kept) const {
  if (!config_.pixels)
    return std::memcmp(s.observation, kept.data(), sizeof(float) * kept.size()) == 0;
  for (std::size_t i = 0; i < kept.size(); ++i)
    if (float(s.frame[i]) != kept[i]) return false;
  return true;
}

// A pixel run has no critic file format yet: its networks are in the checkpoint only.
std::vector<const char*> TrainingLoop::checkpoint_files() const {
  if (config_.pixels) return {"checkpoint.safetensors"};
  return {std::begin(kCheckpointFiles), std::end(kCheckpointFiles)};
}

void TrainingLoop::check_run_directory(bool has_checkpoint) {
  if (has_checkpoint) {
    const auto saved = saved_config(config_.out);
    if (!saved)
      throw std::invalid_argument("'" + config_.out +
                                  "' holds a checkpoint but no config.yaml; use another out");
    const std::string diff = differences(*saved, config_);
    if (!diff.empty())
      throw std::invalid_argument("'" + config_.out +
                                  "' holds a run with other settings (only steps, threads and "
                                  "progress_seconds may change on resume); use another out:" +
                                  diff);
  }
  const fs::path out(config_.out);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out))
    throw std::invalid_argument("out: cannot create directory '" + config_.out +
                                "': " + (ec ? ec.message() : "not a directory"));
  if (::access(out.c_str(), W_OK | X_OK) != 0)
    throw std::invalid_argument("out: directory '" + config_.out + "' is not writable");
  // What a SIGKILL or power loss during a write left: temporaries, a checkpoint never committed.
  for (const std::string& path : support::remove_stale_temporaries(config_.out))
    if (progress_) *progress_ << "removed " << path << " (a write cut short)\n";
  for (const char* name : kCheckpointFiles)
    if (fs::remove(out / (std::string(name) + kStaged), ec) && progress_)
      *progress_ << "removed " << (out / (std::string(name) + kStaged)).string()
                 << " (a checkpoint never completed)\n";
}

void TrainingLoop::start_fresh() {
  if (!config_.critic_init.empty() && state_) agent().set_critic(load_critic(config_.critic_init));
  if (!files_) return;
  const fs::path out(config_.out);
  TrainConfig used = config_;
  used.threads = config_.resolved_threads();
  write_file(out / "config.yaml", to_yaml(used));
  write_file(out / "eval.csv", eval_header(config_.eval_episodes) + "\n");
  write_file(out / "train.csv", std::string(kTrainHeader) + "\n");
  write_file(out / "episodes.csv", std::string(kEpisodesHeader) + "\n");
  if (monitors_ntk()) write_file(out / "ntk.csv", std::string(kNtkHeader) + "\n");
  save_critic_init();
  eval_csv_.open(out / "eval.csv", std::ios::app);
  train_csv_.open(out / "train.csv", std::ios::app);
  episodes_csv_.open(out / "episodes.csv", std::ios::app);
  if (monitors_ntk()) ntk_csv_.open(out / "ntk.csv", std::ios::app);
}

void TrainingLoop::save_critic_init() {
  const std::string path = (fs::path(config_.out) / "critic_init.safetensors").string();
  if (pixel_) {
    nn::SafeTensors st;
    pixel_->agent().save_critic(st);
    st.metadata["task"] = config_.task;
    st.metadata["step"] = "0";
    nn::save_safetensors(path, st);
    return;
  }
  save_critic(path, agent().critic(), {{"task", config_.task}, {"step", "0"}});
}

void TrainingLoop::set_initial_critic(const std::string& path) {
  if (step_ > 0 || resumed_ || in_episode_)
    throw std::logic_error("training loop: a critic can only be set before the first step");
  if (!fs::is_regular_file(path))
    throw std::invalid_argument("critic_init: no file '" + path + "'");
  if (pixel_) {
    pixel_->agent().load_critic(nn::load_safetensors(path));
  } else {
    check_critic_file(path, agent().critic_spec());
    agent().set_critic(load_critic(path));
  }
  config_.critic_init = path;
  if (!files_) return;
  TrainConfig used = config_;
  used.threads = config_.resolved_threads();
  write_file(fs::path(config_.out) / "config.yaml", to_yaml(used));
  save_critic_init();
}

void TrainingLoop::resume() {
  const nn::SafeTensors st = nn::load_safetensors(checkpoint_path());
  if (st.meta("loop.checkpoint_replay") != "1")
    throw std::invalid_argument(checkpoint_path() +
                                " holds no replay buffer (checkpoint_replay false): the run "
                                "cannot be resumed exactly; use another out");
  agent_->load(st, /*with_replay=*/true);
  // The loop's counters, each within what a run of these settings can reach: a damaged or edited
  // checkpoint is refused instead of resuming into nonsense (e.g. "done" at step 10^11).
  TrainConfig saved;
  try {
    saved = train_config_from_yaml(st.meta("config"));
  } catch (const std::exception& e) {
    throw nn::CheckpointError(checkpoint_path() +
                              ": metadata 'config' is not the run's settings (" + e.what() + ")");
  }
  auto get = [&](const char* key, std::int64_t lo, std::int64_t hi) {
    return integer(checkpoint_path() + ": loop." + key, st.meta(std::string("loop.") + key), lo,
                   hi);
  };
  step_ = get("step", 0, saved.steps);
  updates_ = get("updates", 0, step_);
  // Every training episode takes a step; each is followed by at most one evaluation round.
  episode_ = get("episode", 0, (step_ + 1) * (config_.eval_episodes + 1));
  train_episodes_ = get("train_episodes", 0, episode_);
  in_episode_ = get("in_episode", 0, 1) == 1;
  eval_episode_ = get("eval_episode", 0, 1) == 1;
  done_ = get("done", 0, 1) == 1;
  next_eval_ = get("next_eval", 0, step_ + config_.eval_every);
  next_checkpoint_ = get("next_checkpoint", 0, step_ + config_.checkpoint_every);
  eval_left_ = int(get("eval_left", 0, config_.eval_episodes));
  eval_step_ = get("eval_step", 0, step_);
  last_eval_step_ = get("last_eval_step", -1, step_);
  rows_episodes_ = get("rows_episodes", episode_, episode_);  // one row per finished episode
  rows_eval_ = get("rows_eval", 0, rows_episodes_);
  rows_train_ = get("rows_train", 0, step_ + 1);
  stat_count_ = get("stat_count", 0, updates_);
  actor_stat_count_ = get("actor_stat_count", 0, stat_count_);
  if (monitors_ntk()) {
    rows_ntk_ = get("rows_ntk", 0, updates_ + 2);  // rows at 0, every ntk_every and the last
    next_ntk_ = get("next_ntk", 0, updates_ + config_.ntk_every);
    if (get("ntk_probe", 0, 1) == 1) {
      probe_.emplace();
      probe_->read_from(st, "loop.ntk_probe.", agent_->observation_size(), shape_.action_dim);
    }
  }
  auto number = [&](const char* key) {
    return unhex(checkpoint_path() + ": loop." + key, st.meta(std::string("loop.") + key));
  };
  episode_return_ = number("episode_return");
  last_train_return_ = number("last_train_return");
  wall_before_ = std::max(0.0, number("wall_s"));
  st.read("loop.stat_sums", {6}, stat_sums_);
  const std::int64_t done_evals = get("eval_returns", 0, config_.eval_episodes);
  eval_returns_.resize(std::size_t(done_evals));
  if (done_evals) st.read("loop.eval_returns", {done_evals}, eval_returns_.data());
  // The last finished evaluation, for the progress line and the final summary (checkpoints
  // written before it was saved resume without it).
  if (last_eval_step_ >= 0 && st.contains("loop.last_eval_returns")) {
    EvalRecord eval{last_eval_step_, std::vector<double>(std::size_t(config_.eval_episodes))};
    st.read("loop.last_eval_returns", {config_.eval_episodes}, eval.returns.data());
    last_eval_ = eval;
  }
  const std::int64_t a = shape_.action_dim;
  const std::int64_t length = get("episode_step", 0, shape_.episode_length);
  episode_actions_.resize(std::size_t(length * a));
  if (length) {
    st.read("loop.episode_actions", {length, a}, episode_actions_.data());
    st.read("loop.last_obs", {std::int64_t(last_obs_.size())}, last_obs_.data());
  }
  if (in_episode_) {
    // The environment's state is the episode's seed and the actions taken since: replay them.
    replay_actions_ = episode_actions_;
    replay_next_ = 0;
    replay_last_obs_ = last_obs_;
    in_episode_ = false;
  }
  const fs::path out(config_.out);
  keep_rows(out / "eval.csv", rows_eval_, eval_header(config_.eval_episodes), 0, step_);
  keep_rows(out / "train.csv", rows_train_, kTrainHeader, 0, step_);
  keep_rows(out / "episodes.csv", rows_episodes_, kEpisodesHeader, 1, step_);
  if (monitors_ntk()) keep_rows(out / "ntk.csv", rows_ntk_, kNtkHeader, 0, step_);
  TrainConfig used = config_;
  used.threads = config_.resolved_threads();
  write_file(out / "config.yaml", to_yaml(used));
  eval_csv_.open(out / "eval.csv", std::ios::app);
  train_csv_.open(out / "train.csv", std::ios::app);
  episodes_csv_.open(out / "episodes.csv", std::ios::app);
  if (monitors_ntk()) ntk_csv_.open(out / "ntk.csv", std::ios::app);
  // A longer budget than the finished run's: go on training.
  if (done_ && step_ < config_.steps) done_ = false;
  resumed_ = true;
}

TrainingLoop::Request TrainingLoop::on_step(const EnvStep& s) {
  learn();
  if (done_) return Request::kDone;
  if (files_ && step_ >= next_checkpoint_ && !replaying()) {
    while (next_checkpoint_ <= step_) next_checkpoint_ += config_.checkpoint_every;
    save_checkpoint();
  }
  if (config_.pixels ? !s.frame : !s.observation)
    throw std::logic_error(std::string("training loop: a step without ") +
                           (config_.pixels ? "a frame (pixel run)" : "an observation"));
  if (!in_episode_) {
    if (!s.first)
      throw std::logic_error("training loop: expected the first observation of episode " +
                             std::to_string(episode_));
    in_episode_ = true;
    // A replayed episode's frames are in the replay buffer already.
    agent_->begin_episode(s, !eval_episode_ && !replaying());
  } else if (!replaying()) {
    return after_action(s);
  } else {
    agent_->observe(&replay_actions_[(replay_next_ - 1) * action_size()], s, false);
  }
  if (replaying()) {
    if (s.episode_over)
      throw std::runtime_error(checkpoint_path() +
                               ": replaying the interrupted episode ended it early (a different "
                               "build or task version?)");
    const float* a = &replay_actions_[replay_next_ * action_size()];
    std::copy(a, a + action_size(), action_.data());
    if (++replay_next_ * action_size() == replay_actions_.size() &&
        !same_observation(s, replay_last_obs_))
      throw std::runtime_error(checkpoint_path() +
                               ": replaying the interrupted episode did not reproduce its state "
                               "(a different build or task version?)");
    if (!replaying()) keep_observation(s);
    return Request::kAct;
  }
  return decide(s);
}

TrainingLoop::Request TrainingLoop::after_action(const EnvStep& s) {
  episode_return_ += s.reward;
  // An unstable simulation's last transition is not physics: dropped. Time limits bootstrap.
  agent_->observe(&episode_actions_[episode_actions_.size() - action_size()], s,
                  !eval_episode_ && !s.unstable);
  if (!eval_episode_ && step_ % config_.log_every == 0) write_train_row();
  if (s.episode_over) return end_episode(/*cut=*/false);
  if (!eval_episode_ && step_ >= config_.steps) return end_episode(/*cut=*/true);
  return decide(s);
}

TrainingLoop::Request TrainingLoop::decide(const EnvStep& s) {
  agent_->choose(eval_episode_, step_, action_.data());
  if (!eval_episode_) learn_pending_ = true;  // update(step_) before the step count moves on
  keep_observation(s);
  episode_actions_.insert(episode_actions_.end(), action_.data(), action_.data() + action_size());
  print_progress(false);
  return Request::kAct;
}

void TrainingLoop::learn() {
  if (!learn_pending_) return;
  learn_pending_ = false;
  const std::int64_t seed_steps =
      config_.pixels ? config_.pixel.init_steps : config_.sac.num_seed_steps;
  if (monitors_ntk() && step_ >= seed_steps && updates_ >= next_ntk_ && agent_->replay_size() > 0)
    record_ntk();
  for (std::int64_t k = agent_->updates_at(step_); k > 0; --k) {
    UpdateStats stats;
    if (!agent_->update(step_, &stats)) break;
    ++updates_;
    stat_sums_[0] += stats.critic_loss;
    stat_sums_[1] += stats.mean_q;
    stat_sums_[2] += stats.alpha;
    ++stat_count_;
    if (stats.actor_updated) {
      stat_sums_[3] += stats.actor_loss;
      stat_sums_[4] += stats.alpha_loss;
      stat_sums_[5] += stats.entropy;
      ++actor_stat_count_;
    }
    print_progress(false);  // pixel SAC+AE's first step is init_steps updates: minutes
  }
  ++step_;
}

TrainingLoop::Request TrainingLoop::end_episode(bool cut) {
  (void)cut;  // a cut episode is recorded like a finished one; its length says where it stopped
  EpisodeRecord record;
  record.episode = episode_;
  record.step = step_;
  record.length = std::int64_t(episode_actions_.size() / action_size());
  record.episode_return = episode_return_;
  record.eval = eval_episode_;
  record.wall_s = wall_seconds();
  char row[160];
  std::snprintf(row, sizeof row, "%lld,%lld,%.4f,%lld,%d,%.3f",
                static_cast<long long>(record.episode), static_cast<long long>(record.step),
                record.episode_return, static_cast<long long>(record.length), record.eval ? 1 : 0,
                record.wall_s);
  append_row(episodes_csv_, row, config_.out, "episodes.csv");
  ++rows_episodes_;
  if (on_episode) on_episode(record);

  if (eval_episode_) {
    eval_returns_.push_back(episode_return_);
    if (--eval_left_ == 0) {
      EvalRecord eval{eval_step_, eval_returns_};
      std::string line = std::to_string(eval_step_) + "," + format_row({eval.mean()}, "%.4f");
      for (double r : eval_returns_) line += "," + format_row({r}, "%.4f");
      append_row(eval_csv_, line.c_str(), config_.out, "eval.csv");
      ++rows_eval_;
      last_eval_step_ = eval_step_;
      last_eval_ = eval;
      eval_returns_.clear();
      eval_episode_ = false;
      if (on_eval) on_eval(eval);
    }
  } else {
    ++train_episodes_;
    last_train_return_ = episode_return_;
    const bool over = step_ >= config_.steps;
    if (config_.eval_episodes > 0 && (step_ >= next_eval_ || over) && last_eval_step_ != step_) {
      eval_left_ = config_.eval_episodes;
      eval_step_ = step_;
      eval_episode_ = true;
    }
    while (next_eval_ <= step_) next_eval_ += config_.eval_every;
  }
  start_episode(episode_ + 1);
  if (!eval_episode_ && step_ >= config_.steps) {
    done_ = true;
    // The last row: the final critic (critic.safetensors), unless the last row measured it.
    if (monitors_ntk() && probe_ && updates_ > next_ntk_ - config_.ntk_every) record_ntk();
    if (files_) save_checkpoint();
    print_progress(true);
    return Request::kDone;
  }
  return Request::kReset;
}

void TrainingLoop::start_episode(std::int64_t episode) {
  episode_ = episode;
  in_episode_ = false;
  episode_return_ = 0;
  episode_actions_.clear();
}

void TrainingLoop::write_train_row() {
  TrainRecord r;
  r.step = step_;
  r.episodes = train_episodes_;
  r.updates = updates_;
  r.last_return = last_train_return_;
  auto mean = [](double sum, std::int64_t n) { return n ? sum / double(n) : 0.0; };
  r.critic_loss = mean(stat_sums_[0], stat_count_);
  r.mean_q = mean(stat_sums_[1], stat_count_);
  r.alpha = stat_count_ ? mean(stat_sums_[2], stat_count_) : agent_->alpha();
  r.actor_loss = mean(stat_sums_[3], actor_stat_count_);
  r.alpha_loss = mean(stat_sums_[4], actor_stat_count_);
  r.entropy = mean(stat_sums_[5], actor_stat_count_);
  const auto now = std::chrono::steady_clock::now();
  const double dt = std::chrono::duration<double>(now - last_row_time_).count();
  r.steps_per_second = dt > 0 ? double(step_ - last_row_step_) / dt : 0;
  last_row_time_ = now;
  last_row_step_ = step_;
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%lld,%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g",
                static_cast<long long>(r.step), static_cast<long long>(r.episodes), r.last_return,
                r.critic_loss, r.mean_q, r.actor_loss, r.alpha_loss, r.alpha, r.entropy);
  append_row(train_csv_, buf, config_.out, "train.csv");
  ++rows_train_;
  for (double& s : stat_sums_) s = 0;
  stat_count_ = actor_stat_count_ = 0;
  if (on_train_row) on_train_row(r);
}

void TrainingLoop::record_ntk() {
  if (!probe_) {
    probe_ = agent_->draw_ntk_probe(config_.ntk_probe, config_.seed);
    if (files_)
      save_ntk_probe((fs::path(config_.out) / "ntk_probe.safetensors").string(), *probe_,
                     config_.task);
  }
  NtkRecord r = agent_->measure_ntk(*probe_);
  r.step = step_;
  r.updates = updates_;
  while (next_ntk_ <= updates_) next_ntk_ += config_.ntk_every;
  append_row(ntk_csv_, ntk_row(r).c_str(), config_.out, "ntk.csv");
  ++rows_ntk_;
  if (on_ntk) on_ntk(r);
}

double TrainingLoop::wall_seconds() const {
  return wall_before_ +
         std::chrono::duration<double>(std::chrono::steady_clock::now() - session_start_).count();
}

std::string TrainingLoop::save_checkpoint() {
  if (!files_) throw std::logic_error("training loop: no run directory (out) to save into");
  learn();
  nn::SafeTensors st;
  agent_->save(st, config_.checkpoint_replay);
  st.metadata["task"] = config_.task;
  st.metadata["config"] = to_yaml(config_);
  auto put = [&](const char* key, std::int64_t v) {
    st.metadata[std::string("loop.") + key] = std::to_string(v);
  };
  // Saved between two steps, the current episode is either awaiting its first observation or
  // awaiting the observation that follows its last action.
  const bool in_episode = in_episode_ || !replay_actions_.empty();
  put("checkpoint_replay", config_.checkpoint_replay);
  put("step", step_);
  put("updates", updates_);
  put("episode", episode_);
  put("train_episodes", train_episodes_);
  put("in_episode", in_episode);
  put("eval_episode", eval_episode_);
  put("done", done_);
  put("next_eval", next_eval_);
  put("next_checkpoint", next_checkpoint_);
  put("eval_left", eval_left_);
  put("eval_step", eval_step_);
  put("last_eval_step", last_eval_step_);
  put("rows_eval", rows_eval_);
  put("rows_train", rows_train_);
  put("rows_episodes", rows_episodes_);
  put("rows_ntk", rows_ntk_);
  put("next_ntk", next_ntk_);
  put("ntk_probe", probe_.has_value());
  if (probe_) probe_->add_to(st, "loop.ntk_probe.");
  put("stat_count", stat_count_);
  put("actor_stat_count", actor_stat_count_);
  put("eval_returns", std::int64_t(eval_returns_.size()));
  st.metadata["loop.episode_return"] = hex(episode_return_);
  st.metadata["loop.last_train_return"] = hex(last_train_return_);
  st.metadata["loop.wall_s"] = hex(wall_seconds());
  st.add("loop.stat_sums", {6}, stat_sums_);
  if (!eval_returns_.empty())
    st.add("loop.eval_returns", {std::int64_t(eval_returns_.size())}, eval_returns_.data());
  if (last_eval_)
    st.add("loop.last_eval_returns", {std::int64_t(last_eval_->returns.size())},
           last_eval_->returns.data());
  const auto a = std::int64_t(action_size());
  const auto length = std::int64_t(episode_actions_.size()) / a;
  put("episode_step", length);
  if (length) {
    st.add("loop.episode_actions", {length, a}, episode_actions_.data());
    st.add("loop.last_obs", {std::int64_t(last_obs_.size())},
           replaying() ? replay_last_obs_.data() : last_obs_.data());
  }
  const std::map<std::string, std::string> extra{{"task", config_.task},
                                                 {"step", std::to_string(step_)}};

  // All three staged, then renamed (the checkpoint last): a failed write (a full disk) leaves the
  // previous three as they were, never a critic older or newer than its checkpoint.
  const fs::path out(config_.out);
  auto staged = [&](const char* name) { return (out / (std::string(name) + kStaged)).string(); };
  try {
    if (state_) {
      save_critic(staged("critic.safetensors"), agent().critic(), extra);
      nn::SafeTensors actor;
      actor.metadata = extra;
      agent().actor().add_to(actor);
      nn::save_safetensors(staged("actor.safetensors"), actor);
    }
    nn::save_safetensors(staged("checkpoint.safetensors"), st);
  } catch (...) {
    std::error_code ec;
    for (const char* name : checkpoint_files()) fs::remove(staged(name), ec);
    throw;
  }
  for (const char* name : checkpoint_files()) fs::rename(staged(name), out / name);
  return checkpoint_path();
}

void TrainingLoop::print_progress(bool force) {
  if (!progress_) return;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_progress_).count();
  if (!force && since < config_.progress_seconds) return;
  const double rate = since > 0 ? double(step_ - last_progress_step_) / since : 0;
  const double update_rate = since > 0 ? double(updates_ - last_progress_updates_) / since : 0;
  char buf[320], eval[64] = "none yet";
  if (last_eval_)
    std::snprintf(eval, sizeof eval, "%.1f @ %lld", last_eval_->mean(),
                  static_cast<long long>(last_eval_->step));
  const std::string eta =
      support::format_duration(rate > 0 ? double(config_.steps - step_) / rate : -1);
  std::snprintf(buf, sizeof buf,
                "step %lld/%lld  %.3g steps/s  updates %lld (%.3g/s)  episodes %lld (last return "
                "%.1f)  eval %s  ETA %s",
                static_cast<long long>(step_), static_cast<long long>(config_.steps), rate,
                static_cast<long long>(updates_), update_rate,
                static_cast<long long>(train_episodes_), last_train_return_, eval, eta.c_str());
  *progress_ << buf << std::endl;
  last_progress_ = now;
  last_progress_step_ = step_;
  last_progress_updates_ = updates_;
}

TaskShape shape_of(const tasks::Task& task, const std::string& name, int action_repeat,
                   int image_size) {
  return TaskShape{name,          task.obs_dim(), task.action_dim(), task.episode_length(),
                   action_repeat, image_size};
}

bool run_in_process(TrainingLoop& loop, tasks::Task& task, const std::function<bool()>& stop) {
  Eigen::VectorXf action(task.action_dim());
  const int size = loop.config().pixels ? loop.config().pixel.image_size : 0;
  std::vector<std::uint8_t> frame(std::size_t(3 * size * size));
  auto request = loop.begin();
  while (request != TrainingLoop::Request::kDone) {
    EnvStep s;
    if (request == TrainingLoop::Request::kReset) {
      task.reset(loop.episode_seed());
      s.first = true;
    } else {
      std::copy(loop.action(), loop.action() + action.size(), action.data());
      const tasks::StepResult r = task.step(action);
      s.reward = r.reward;
      s.terminal = r.terminal;
      s.unstable = r.unstable;
      s.episode_over = r.episode_over();
    }
    s.observation = task.observation().data();
    if (size > 0) {  // HWC rows top-down to CHW, as dmc2gym's pixel wrapper transposes
      const std::uint8_t* rgb = task.render(size, size).rgb.data();
      for (int c = 0; c < 3; ++c)
        for (int i = 0; i < size * size; ++i)
          frame[std::size_t(c * size * size + i)] = rgb[i * 3 + c];
      s.frame = frame.data();
    }
    request = loop.on_step(s);
    loop.learn();  // pytorch_sac's order: the action, the update, then the environment's step
    if (stop && request != TrainingLoop::Request::kDone && stop()) {
      loop.save_checkpoint();
      return false;
    }
  }
  return true;
}

}  // namespace ntk_sac::sac
