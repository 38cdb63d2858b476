// A DeepMind-Control-equivalent task on MuJoCo 2.2: fixed-length episodes, actions in [-1, 1]
// mapped onto each actuator's ctrlrange, rewards in [0, 1], seeded initial states.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "ntk_sac/tasks/helpers.h"
#include "ntk_sac/tasks/image.h"

namespace ntk_sac::tasks {

class Renderer;

/// Static description of a task, as `ntk_sac tasks` prints it.
struct TaskSpec {
  std::string name;        ///< e.g. "cartpole_swingup"
  std::string model_file;  ///< MJCF file name inside the models directory
  int obs_dim = 0;
  int action_dim = 0;
  double control_timestep = 0;  ///< seconds per control step (before action repeat)
  int physics_substeps = 1;     ///< mj_step calls per control step
  int episode_steps = 1000;     ///< control steps per episode (before action repeat)
  std::string camera;           ///< camera used for pixel observations
};

/// Outcome of one agent step. DMC episodes end only at the time limit: `truncated`, never
/// `terminal`. If the simulation became unstable the episode ends with `unstable` (and neither
/// `terminal` nor `truncated`): the transition is not physics and a learner should drop it.
struct StepResult {
  double reward = 0;  ///< summed over the action repeat
  bool terminal = false;
  bool truncated = false;
  bool unstable = false;
  bool episode_over() const { return terminal || truncated || unstable; }
};

struct TaskOptions {
  int action_repeat = 1;  ///< control steps per agent step; rewards are summed
  std::string model_dir;  ///< empty: models_directory()
};

/// Base class: owns the model and data, maps actions, counts steps, detects instability.
/// Subclasses supply the domain: randomised initial state, observation and reward.
/// A task is not thread-safe; use one per thread.
class Task {
 public:
  /// Loads spec.model_file and checks it against the spec (nu == action_dim, timestep *
  /// physics_substeps == control_timestep). Throws std::runtime_error naming the file otherwise.
  Task(TaskSpec spec, const TaskOptions& options);
  virtual ~Task();
  Task(const Task&) = delete;
  Task& operator=(const Task&) = delete;

  const TaskSpec& spec() const { return spec_; }
  const std::string& name() const { return spec_.name; }
  int obs_dim() const { return spec_.obs_dim; }
  int action_dim() const { return spec_.action_dim; }
  int action_repeat() const { return action_repeat_; }
  /// Agent steps per episode: episode_steps / action_repeat (rounded up).
  int episode_length() const;
  /// Agent steps taken in the current episode.
  int step_count() const { return step_; }
  /// Control steps taken in the current episode (step_count() * action_repeat, at most).
  int control_step_count() const { return control_steps_; }
  /// True after the step that ended the episode, until the next reset().
  bool episode_over() const { return episode_over_; }

  /// Starts a new episode. `seed` reseeds the task's generator; without it the generator runs on.
  /// The same seed gives the same episode, bit for bit, on the same build.
  void reset(std::uint64_t seed);
  void reset();

  /// Advances one agent step with `action` in [-1, 1]^action_dim (values outside are clipped,
  /// non-finite values become 0). Allocates nothing. Throws std::logic_error after the episode is
  /// over (call reset()). Afterwards data() is in sync with the new qpos/qvel (xpos, xmat,
  /// position/velocity sensors), as in dm_control; code that edits qpos/qvel between steps should
  /// call mj_forward so that the next step starts from consistent derived quantities.
  StepResult step(const Eigen::Ref<const Eigen::VectorXf>& action);

  /// The current observation, in the reference order, as float.
  const Eigen::VectorXf& observation() const { return obs_; }
  /// The clipped action of the last step, in [-1, 1].
  const Eigen::VectorXd& last_action() const { return action_; }

  const mjModel* model() const { return model_; }
  mjData* data() const { return data_; }
  /// Id of spec().camera in the model.
  int camera_id() const { return camera_id_; }

  /// Renders the current state from the task's camera (RGB, rows top-down). The renderer (an EGL
  /// context, see renderer.h) is created on the first call and kept; a different size recreates it.
  const Image& render(int width = 84, int height = 84);

  /// Writes the action in [-1, 1] linearly onto each actuator's ctrlrange (unlimited actuators take
  /// it unchanged). Public so that tests and tools can check the mapping.
  static void map_action(const mjModel* model, const double* action, mjtNum* ctrl);

 protected:
  /// Sets the initial state of an episode (qpos, qvel, model parameters that change per episode)
  /// from `rng`; called after mj_resetData, followed by mj_forward.
  virtual void initialize_episode(std::mt19937_64& rng) = 0;
  /// Writes obs_dim values from the current (forward-computed) state.
  virtual void write_observation(double* out) const = 0;
  /// Reward of the current state, in [0, 1]; `action` is the clipped action just applied.
  virtual double reward(const Eigen::VectorXd& action) const = 0;

  // Helpers for subclasses. Name lookups throw std::runtime_error if the name is missing.
  int body(const char* name) const;
  int joint(const char* name) const;
  int site(const char* name) const;
  int geom(const char* name) const;
  int sensor(const char* name) const;
  int actuator(const char* name) const;
  /// Sensor reading (its sensordata slice) and its dimension.
  const mjtNum* sensor_data(int sensor_id) const {
    return data_->sensordata + model_->sensor_adr[sensor_id];
  }
  int sensor_dim(int sensor_id) const { return model_->sensor_dim[sensor_id]; }
  /// qpos / qvel address of a joint.
  int qpos_adr(int joint_id) const { return model_->jnt_qposadr[joint_id]; }
  int dof_adr(int joint_id) const { return model_->jnt_dofadr[joint_id]; }
  /// Element of a body's world rotation matrix, e.g. xmat(body, kZZ).
  mjtNum xmat(int body_id, int element) const { return data_->xmat[9 * body_id + element]; }
  /// dm_control's randomize_limited_and_rotational_joints (see helpers.h).
  void randomize_limited_and_rotational_joints(std::mt19937_64& rng);
  /// mj_forward / mj_step guarded against MuJoCo errors; throw std::runtime_error on an error.
  /// For initialisations that need contacts (ncon) or settle the model by stepping.
  void forward();
  void physics_step(int count = 1);

  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;

 private:
  void update_observation();
  bool state_is_bad() const;
  void report_instability(const char* reason);

  TaskSpec spec_;
  int action_repeat_ = 1;
  int step_ = 0;
  int control_steps_ = 0;
  bool episode_over_ = false;
  int camera_id_ = -1;
  std::mt19937_64 rng_;
  Eigen::VectorXf obs_;
  Eigen::VectorXd obs_d_;
  Eigen::VectorXd action_;  // clipped action of the current step
  std::unique_ptr<Renderer> renderer_;
  Image frame_;
};

/// Seed of episode `episode` (from 0) of the seeded sequence of run seed `seed`. `ntk_sac collect`,
/// sim_node and the SAC training loop all reset episode e with it, so that the same seed gives the
/// same episodes in each of them, whatever came before episode e.
std::uint64_t episode_seed(std::uint64_t seed, std::uint64_t episode);
/// Seed of the uniform random policy's generator in episode `episode` (collect and random_agent).
std::uint64_t random_policy_seed(std::uint64_t seed, std::uint64_t episode);

/// Every task name, sorted.
std::vector<std::string> task_names();
/// What a task name may be, wherever one is read (bags, requests, options): never a path.
inline constexpr const char* kTaskNameRule = "1 to 64 letters, digits, '_' or '-'";
/// Whether `name` follows kTaskNameRule (whether or not this build has the task).
bool is_task_name(const std::string& name);
/// Creates a task by name and resets it with seed 0; throws std::invalid_argument listing the valid
/// names if unknown, std::runtime_error naming the file and MuJoCo's message if the model fails to
/// load.
std::unique_ptr<Task> make_task(const std::string& name, const TaskOptions& options = {});
/// Specs of every task, sorted by name (loads nothing).
std::vector<TaskSpec> task_specs();
/// Spec of one task; throws std::invalid_argument like make_task.
TaskSpec task_spec(const std::string& name);
/// Where MJCF models are read from: $NTK_SAC_MODEL_DIR if set, else the source tree's models/
/// (compile definition NTK_SAC_MODEL_DIR) if it exists, else the installed share/ntk_sac/models.
std::string models_directory();

}  // namespace ntk_sac::tasks
