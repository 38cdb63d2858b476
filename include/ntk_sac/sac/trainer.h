// The in-process SAC trainer: pytorch_sac's train.py loop on a task of ntk_sac::tasks, with
// evaluation, CSV logs, checkpoints and exact resumption (docs/sac.md).
//
// Files in the run directory:
//   config.yaml              every setting used
//   eval.csv                 step, mean_return, return_1..return_E
//   train.csv                step, episode, episode_return, means of the losses over the interval
//   checkpoint.safetensors   everything needed to resume (agent, optimisers, replay, generators,
//                            loop state, the current episode's actions), written atomically
//   critic.safetensors       the double critic (save_critic format) and actor.safetensors
//                            (trunk.*) of the last checkpoint, for other tools
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/config.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::sac {

class Trainer {
 public:
  enum class Outcome { kCompleted, kInterrupted };

  /// Checks everything before any work: the settings, the task name, that the output directory
  /// can be created and written, and the --critic-init file's architecture; throws
  /// std::invalid_argument (or nn::CheckpointError) with a message naming the problem. Resumes if
  /// the directory holds a checkpoint of a run with the same settings (steps and threads may
  /// differ), and refuses a directory holding a run with other settings.
  explicit Trainer(TrainConfig config, std::ostream* progress = nullptr);
  ~Trainer();

  /// Trains until config.steps. Returns kInterrupted, after saving a checkpoint, when *stop
  /// becomes true (checked after every step) or when the step count reaches stop_at (>= 0).
  Outcome run(const std::atomic<bool>* stop = nullptr, std::int64_t stop_at = -1);

  bool resumed() const { return resumed_; }
  std::int64_t step() const { return step_; }
  const TrainConfig& config() const { return config_; }
  SacAgent& agent() { return *agent_; }
  double last_eval_return() const { return last_eval_return_; }
  std::string checkpoint_path() const;

  /// The settings saved in a run directory, if it holds a run (config.yaml).
  static std::optional<TrainConfig> saved_config(const std::string& out);

 private:
  void start_fresh();
  void resume();
  void reset_episode();
  void evaluate();
  void save_checkpoint();
  void write_train_row();
  void print_progress(bool force);

  TrainConfig config_;
  std::ostream* progress_;
  std::unique_ptr<tasks::Task> task_, eval_task_;
  std::unique_ptr<SacAgent> agent_;
  bool resumed_ = false;

  // Loop state (all of it in the checkpoint).
  std::int64_t step_ = 0;
  std::int64_t episode_ = 0;  // index of the current (or next) training episode
  bool need_reset_ = true;
  double episode_return_ = 0;
  double last_episode_return_ = 0;
  std::int64_t eval_count_ = 0;
  double last_eval_return_ = 0;
  std::int64_t last_eval_step_ = -1;
  std::vector<float> episode_actions_;  // this episode's actions, to rebuild the task on resume
  double stat_sums_[7] = {};            // train.csv interval means: see write_train_row
  std::int64_t stat_count_ = 0, actor_stat_count_ = 0;
  double wall_before_ = 0;  // seconds spent in earlier sessions of the run

  Eigen::VectorXf obs_, action_;
  std::ofstream eval_csv_, train_csv_;
  std::chrono::steady_clock::time_point session_start_, last_progress_;
  std::int64_t last_progress_step_ = 0;
};

}  // namespace ntk_sac::sac
