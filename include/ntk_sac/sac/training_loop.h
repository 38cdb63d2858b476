// The SAC training loop (pytorch_sac's train.py), driven one environment step at a time, so that
// `ntk_sac train` (an in-process task, run_in_process below) and agent_node (topic callbacks) run
// the same loop and write the same run directory. The driver shows each observation; the loop
// answers an action, asks for a reset into a given episode of the run's seeded sequence
// (tasks::episode_seed(seed, episode)), or ends.
//
// Episodes: every episode, training or evaluation, is the next of one seeded sequence 0, 1, 2, ...
// Evaluation: after the training episode in which the training step count reaches a multiple of
// eval_every, and after the last one (training stops mid-episode at `steps`: the episode is cut),
// eval_episodes deterministic episodes (tanh(mu)), neither stored nor counted as training steps.
// Order per training step, as pytorch_sac: choose the action, update (learn()), step the task.
// The agent is a LoopAgent (loop_agent.h): the state agent, or with `pixels` the SAC+AE agent on
// frames of the task's camera (its critic_init is a pixel critic file; no critic.safetensors or
// actor.safetensors beside its checkpoints).
//
// The run directory (docs/sac.md):
//   config.yaml              every setting (sac/settings.h), each with its help
//   eval.csv                 step, mean_return, return_1..return_E
//   train.csv                step, episode, episode_return, means of the losses over log_every
//   episodes.csv             episode, step, return, length, eval, wall_s (one row per episode)
//   ntk.csv                  the critic's NTK metrics and TD interference on a fixed probe every
//                            ntk_every updates, from before the first to the last (ntk_monitor.h)
//   ntk_probe.safetensors    that probe (`ntk_sac ntk --probe` reads it)
//   checkpoint.safetensors   everything needed to resume exactly (agent, optimisers, replay,
//                            generators, loop state, the current episode's actions), atomic
//   critic.safetensors       the double critic (save_critic format) and actor.safetensors
//                            (trunk.*) of the last checkpoint, for other tools
//   critic_init.safetensors  the critic the run started from (paired comparisons share it)
// Resume: a run directory holding a checkpoint of the same settings (steps, threads, out and
// progress_seconds may differ) continues where it stopped; the loop first asks for a reset into
// the interrupted episode and replays its actions, then goes on as if never stopped.
#pragma once

#include <chrono>
#include <cstdint>
#include <fstream>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/config.h"
#include "ntk_sac/sac/loop_agent.h"
#include "ntk_sac/sac/ntk_monitor.h"

namespace ntk_sac::tasks {
class Task;
}

namespace ntk_sac::sac {

/// The task the loop trains on (from tasks::Task or from the simulator's task_info).
struct TaskShape {
  std::string name;
  int obs_dim = 0, action_dim = 0, episode_length = 0, action_repeat = 1;
  int image_size = 0;  ///< pixel runs: the frames are 3 x image_size x image_size
};

/// One finished episode (episodes.csv).
struct EpisodeRecord {
  std::int64_t episode = 0, step = 0, length = 0;
  double episode_return = 0, wall_s = 0;
  bool eval = false;
};

/// One train.csv row: means over the updates since the previous row.
struct TrainRecord {
  std::int64_t step = 0, episodes = 0, updates = 0;
  double last_return = 0;  ///< of the last finished training episode
  double critic_loss = 0, mean_q = 0, actor_loss = 0, alpha_loss = 0, alpha = 0, entropy = 0;
  double steps_per_second = 0;  ///< since the previous row (not in train.csv: wall clock)
};

/// One evaluation (eval.csv).
struct EvalRecord {
  std::int64_t step = 0;
  std::vector<double> returns;
  double mean() const;
};

class TrainingLoop {
 public:
  enum class Request { kAct, kReset, kDone };

  /// Checks everything before any work: the settings, that `shape` matches the settings (task,
  /// action repeat), that config.out can be created and written, the critic_init file's
  /// architecture, and that a run directory holding a run has the same settings; throws
  /// std::invalid_argument (or nn::CheckpointError) naming the problem. Resumes from a checkpoint
  /// there. With an empty config.out nothing is written (no files, no resume).
  TrainingLoop(TrainConfig config, TaskShape shape, std::ostream* progress = nullptr);
  ~TrainingLoop();
  TrainingLoop(const TrainingLoop&) = delete;
  TrainingLoop& operator=(const TrainingLoop&) = delete;

  /// The first request: kReset (into episode()), or kDone for a finished run.
  Request begin() const { return done_ ? Request::kDone : Request::kReset; }
  /// Index and seed of the episode the environment must start after a kReset.
  std::int64_t episode() const { return episode_; }
  std::uint64_t episode_seed() const;

  /// Takes what the environment shows and answers: kAct (action() holds the action), kReset or
  /// kDone. Call learn() after sending the action; the next on_step() does it otherwise.
  Request on_step(const EnvStep& step);
  const float* action() const { return action_.data(); }
  /// This step's SAC update (none while replaying, in evaluation episodes and seed steps).
  void learn();

  /// Starts from the double critic in `path` instead (both critics and the target; before any
  /// step only): checks its architecture, records it as critic_init and in critic_init.safetensors.
  void set_initial_critic(const std::string& path);

  /// Saves checkpoint.safetensors (atomically) with critic.safetensors and actor.safetensors;
  /// returns its path. Consistent between any two calls of on_step (SIGINT handlers call it).
  std::string save_checkpoint();

  /// Called after each finished episode, train.csv row and evaluation (agent_node publishes them).
  std::function<void(const EpisodeRecord&)> on_episode;
  std::function<void(const TrainRecord&)> on_train_row;
  std::function<void(const EvalRecord&)> on_eval;
  std::function<void(const NtkRecord&)> on_ntk;

  bool resumed() const { return resumed_; }
  bool done() const { return done_; }
  bool replaying() const { return replay_next_ < replay_actions_.size() / action_size(); }
  std::int64_t step() const { return step_; }  ///< training steps taken
  std::int64_t updates() const { return updates_; }
  const TrainConfig& config() const { return config_; }
  const TaskShape& shape() const { return shape_; }
  /// The state agent; a logic_error in a pixel run.
  SacAgent& agent();
  std::optional<EvalRecord> last_eval() const { return last_eval_; }
  std::string checkpoint_path() const;

  /// The settings saved in a run directory, if it holds a run (config.yaml).
  static std::optional<TrainConfig> saved_config(const std::string& out);

 private:
  std::size_t action_size() const { return std::size_t(shape_.action_dim); }
  /// Floats of an observation as the loop keeps it (last_obs_): the state, or a frame's bytes.
  std::size_t observation_size() const;
  void keep_observation(const EnvStep& s);
  bool same_observation(const EnvStep& s, const std::vector<float>& kept) const;
  /// The NTK monitor measures state critics only.
  bool monitors_ntk() const { return config_.ntk_every > 0; }
  std::vector<const char*> checkpoint_files() const;
  void check_run_directory(bool has_checkpoint);
  void start_fresh();
  void resume();
  Request after_action(const EnvStep& step);
  Request decide(const EnvStep& step);
  Request end_episode(bool cut);
  void start_episode(std::int64_t episode);
  void write_train_row();
  void record_ntk();
  void save_critic_init();
  void print_progress(bool force);
  double wall_seconds() const;

  TrainConfig config_;
  TaskShape shape_;
  std::ostream* progress_;
  std::unique_ptr<LoopAgent> agent_;
  StateLoopAgent* state_ = nullptr;  ///< agent_ in a state run, else null
  PixelLoopAgent* pixel_ = nullptr;  ///< agent_ in a pixel run, else null
  bool files_ = false;               ///< config.out given: write the run directory
  bool resumed_ = false;

  // Loop state: all of it in the checkpoint.
  std::int64_t step_ = 0;     ///< training steps taken (the pending action included)
  std::int64_t updates_ = 0;  ///< updates done
  std::int64_t episode_ = 0;  ///< index of the current (or next) episode in the sequence
  std::int64_t train_episodes_ = 0;
  bool in_episode_ = false;    ///< the current episode's first observation was seen
  bool eval_episode_ = false;  ///< the current (or next) episode is an evaluation episode
  bool done_ = false;
  double episode_return_ = 0, last_train_return_ = 0;
  std::int64_t next_eval_ = 0, next_checkpoint_ = 0;
  int eval_left_ = 0;           ///< evaluation episodes of this round still to run
  std::int64_t eval_step_ = 0;  ///< the step count this round evaluates
  std::vector<double> eval_returns_;
  std::int64_t last_eval_step_ = -1;
  std::vector<float> episode_actions_;  ///< this episode's actions, to replay it on resume
  std::vector<float> last_obs_;         ///< the observation the pending action answers
  double stat_sums_[6] = {};            ///< critic_loss, mean_q, alpha | actor_loss, alpha_loss,
                                        ///< entropy: sums since the last train.csv row
  std::int64_t stat_count_ = 0, actor_stat_count_ = 0;
  std::int64_t rows_eval_ = 0, rows_train_ = 0, rows_episodes_ = 0, rows_ntk_ = 0;  ///< written
  std::int64_t next_ntk_ = 0;      ///< updates at which the next ntk.csv row is due
  std::optional<NtkProbe> probe_;  ///< drawn when the first update is due
  double wall_before_ = 0;         ///< seconds spent in earlier sessions of the run

  // Not saved.
  bool learn_pending_ = false;
  std::vector<float> replay_actions_;  ///< the interrupted episode's actions, replayed on resume
  std::size_t replay_next_ = 0;
  std::vector<float> replay_last_obs_;  ///< last_obs_ of the checkpoint, checked after replay
  Eigen::VectorXf action_;
  std::optional<EvalRecord> last_eval_;
  std::ofstream eval_csv_, train_csv_, episodes_csv_, ntk_csv_;
  std::chrono::steady_clock::time_point session_start_, last_progress_, last_row_time_;
  std::int64_t last_progress_step_ = 0, last_progress_updates_ = 0, last_row_step_ = 0;
};

/// The loop's task: `config.task` with its action repeat (and for a pixel run the frames'
/// size), as `ntk_sac train` drives it.
TaskShape shape_of(const tasks::Task& task, const std::string& name, int action_repeat,
                   int image_size = 0);

/// Runs `loop` on an in-process task (made with the loop's action repeat) until it is done (true),
/// or until `stop` answers true after a step (false: a checkpoint is saved first). A pixel run
/// sees frames of the task's camera (image_size square, RGB, channels first: dmc2gym's pixel
/// wrapper), rendered after each reset and step.
bool run_in_process(TrainingLoop& loop, tasks::Task& task, const std::function<bool()>& stop = {});

}  // namespace ntk_sac::sac
