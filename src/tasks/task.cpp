// The task base class, MuJoCo's error/warning plumbing and the helpers shared by every domain.
#include "ntk_sac/tasks/task.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>

#include "ntk_sac/tasks/helpers.h"
#include "ntk_sac/tasks/mujoco_support.h"
#include "ntk_sac/tasks/renderer.h"

namespace ntk_sac::tasks {

// ---------------------------------------------------------------------------------------------
// MuJoCo error and warning handlers
// ---------------------------------------------------------------------------------------------
namespace {

thread_local std::jmp_buf* t_guard = nullptr;
thread_local char t_error[1024] = "";
std::atomic<long> g_warning_count{0};

void on_mujoco_error(const char* message) {
  std::snprintf(t_error, sizeof t_error, "%s", message);
  if (t_guard != nullptr) std::longjmp(*t_guard, 1);
  // MuJoCo would continue with the failed operation if the handler returned: stop here instead.
  std::fprintf(stderr, "ntk_sac: fatal MuJoCo error outside a guarded call: %s\n", message);
  std::abort();
}

void on_mujoco_warning(const char* message) {
  g_warning_count.fetch_add(1, std::memory_order_relaxed);
  // The kind is the message without its numbers (DOF index, time), so each kind prints once.
  std::string kind;
  for (const char* c = message; *c != '\0'; ++c) {
    if (!std::isdigit(static_cast<unsigned char>(*c))) kind.push_back(*c);
  }
  static std::mutex mutex;
  static std::set<std::string> seen;
  std::lock_guard<std::mutex> lock(mutex);
  if (seen.insert(kind).second) {
    std::fprintf(stderr, "ntk_sac: MuJoCo warning: %s (further warnings of this kind not shown)\n",
                 message);
  }
}

std::atomic<bool> g_handlers_installed{false};

}  // namespace

void install_mujoco_handlers() {
  if (g_handlers_installed.load(std::memory_order_acquire)) return;
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = on_mujoco_error;
    mju_user_warning = on_mujoco_warning;
    g_handlers_installed.store(true, std::memory_order_release);
  });
}

bool guarded_call(void (*fn)(void*), void* context) noexcept {
  install_mujoco_handlers();
  std::jmp_buf env;
  std::jmp_buf* const previous = t_guard;
  if (setjmp(env) != 0) {
    t_guard = previous;
    return false;
  }
  t_guard = &env;
  fn(context);
  t_guard = previous;
  return true;
}

const char* last_mujoco_error() { return t_error; }

long mujoco_warning_count() { return g_warning_count.load(std::memory_order_relaxed); }

mjModel* load_model(const std::string& path) {
  install_mujoco_handlers();
  // The XML compiler reports its errors through `error`, not mju_error, so no guard is needed
  // (and a longjmp through its C++ frames would not be safe).
  char error[1024] = "";
  mjModel* model = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
  if (model == nullptr) {
    throw std::runtime_error("cannot load MuJoCo model " + path + ": " +
                             (error[0] != '\0' ? error : "unknown error"));
  }
  return model;
}

// ---------------------------------------------------------------------------------------------
// Random draws and joint randomisation
// ---------------------------------------------------------------------------------------------
double uniform(std::mt19937_64& rng, double lo, double hi) {
  double u = std::generate_canonical<double, 53>(rng);
  if (u >= 1.0) u = std::nextafter(1.0, 0.0);  // libstdc++ can return 1.0 (LWG 2524)
  return lo + (hi - lo) * u;
}

double standard_normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform(rng, 0.0, 1.0);  // (0, 1]: log is finite
  const double u2 = uniform(rng, 0.0, 1.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

void random_quaternion_gaussian(std::mt19937_64& rng, mjtNum quat[4]) {
  for (int i = 0; i < 4; ++i) quat[i] = standard_normal(rng);
  if (mju_normalize4(quat) < mjMINVAL) quat[0] = 1;  // mju_normalize4 leaves (1,0,0,0) then
}

void random_quaternion_positive(std::mt19937_64& rng, mjtNum quat[4]) {
  for (int i = 0; i < 4; ++i) quat[i] = uniform(rng, 0.0, 1.0);
  mju_normalize4(quat);
}

void random_limited_quaternion(std::mt19937_64& rng, double max_angle, mjtNum quat[4]) {
  mjtNum axis[3];
  for (int i = 0; i < 3; ++i) axis[i] = standard_normal(rng);
  mju_normalize3(axis);
  mju_axisAngle2Quat(quat, axis, uniform(rng, 0.0, max_angle));
}

void randomize_limited_and_rotational_joints(const mjModel* model, mjData* data,
                                             std::mt19937_64& rng) {
  for (int j = 0; j < model->njnt; ++j) {
    const bool limited = model->jnt_limited[j] != 0;
    const mjtNum* range = model->jnt_range + 2 * j;
    mjtNum* qpos = data->qpos + model->jnt_qposadr[j];
    switch (model->jnt_type[j]) {
      case mjJNT_HINGE:
        if (limited) {
          qpos[0] = uniform(rng, range[0], range[1]);
        } else {
          qpos[0] = uniform(rng, -M_PI, M_PI);
        }
        break;
      case mjJNT_SLIDE:
        if (limited) qpos[0] = uniform(rng, range[0], range[1]);
        break;
      case mjJNT_BALL:
        if (limited) {
          random_limited_quaternion(rng, range[1], qpos);
        } else {
          random_quaternion_gaussian(rng, qpos);
        }
        break;
      case mjJNT_FREE:
        random_quaternion_positive(rng, qpos + 3);
        break;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Task
// ---------------------------------------------------------------------------------------------
Task::Task(TaskSpec spec, const TaskOptions& options)
    : spec_(std::move(spec)), action_repeat_(options.action_repeat) {
  install_mujoco_handlers();
  if (action_repeat_ < 1) {
    throw std::invalid_argument(spec_.name + ": action_repeat must be >= 1");
  }
  const std::string dir = options.model_dir.empty() ? models_directory() : options.model_dir;
  const std::string path = dir + "/" + spec_.model_file;
  model_ = load_model(path);
  try {
    if (model_->nu != spec_.action_dim) {
      throw std::runtime_error(path + ": model has " + std::to_string(model_->nu) +
                               " actuators, task " + spec_.name + " expects " +
                               std::to_string(spec_.action_dim));
    }
    const double control_dt = model_->opt.timestep * spec_.physics_substeps;
    if (std::fabs(control_dt - spec_.control_timestep) > 1e-9) {
      throw std::runtime_error(path + ": timestep " + std::to_string(model_->opt.timestep) + " x " +
                               std::to_string(spec_.physics_substeps) +
                               " substeps does not match control timestep " +
                               std::to_string(spec_.control_timestep));
    }
    if (!spec_.camera.empty()) {
      camera_id_ = mj_name2id(model_, mjOBJ_CAMERA, spec_.camera.c_str());
      if (camera_id_ < 0) throw std::runtime_error(path + ": no camera named " + spec_.camera);
    }
    data_ = mj_makeData(model_);
    if (data_ == nullptr) throw std::runtime_error(path + ": mj_makeData failed");
  } catch (...) {
    mj_deleteModel(model_);
    throw;
  }
  obs_.setZero(spec_.obs_dim);
  obs_d_.setZero(spec_.obs_dim);
  action_.setZero(spec_.action_dim);
}

Task::~Task() {
  renderer_.reset();  // its context refers to the model
  if (data_ != nullptr) mj_deleteData(data_);
  if (model_ != nullptr) mj_deleteModel(model_);
}

int Task::episode_length() const {
  return (spec_.episode_steps + action_repeat_ - 1) / action_repeat_;
}

void Task::reset(std::uint64_t seed) {
  rng_.seed(seed);
  reset();
}

void Task::reset() {
  mj_resetData(model_, data_);  // also clears the warning counters and MuJoCo's stack
  initialize_episode(rng_);
  forward();
  step_ = 0;
  control_steps_ = 0;
  episode_over_ = false;
  action_.setZero();
  update_observation();
}

void Task::map_action(const mjModel* model, const double* action, mjtNum* ctrl) {
  for (int i = 0; i < model->nu; ++i) {
    if (model->actuator_ctrllimited[i]) {
      const mjtNum lo = model->actuator_ctrlrange[2 * i];
      const mjtNum hi = model->actuator_ctrlrange[2 * i + 1];
      ctrl[i] = lo + 0.5 * (action[i] + 1.0) * (hi - lo);
    } else {
      ctrl[i] = action[i];
    }
  }
}

namespace {
struct SubstepJob {
  const mjModel* model;
  mjData* data;
  int count;
};
// Physics steps that leave positions, velocities and everything derived from them (xpos, xmat,
// site_xpos, position/velocity sensors) in sync with the new qpos/qvel, as dm_control's "legacy"
// Physics.step does (mj_step, then mj_step1): a plain mj_step would leave those fields one step
// behind. The same computations, without doing the position/velocity stages twice: the state is
// always one mj_step1 ahead (reset ends with mj_forward, every step with mj_step1), so Euler and
// implicit steps are mj_step2 + mj_step1, and RK4 steps are mj_step minus its position/velocity
// stages (mj_forwardSkip from mjSTAGE_VEL) + mj_step1. Each costs one mj_step. Acceleration-stage
// sensors (touch, accelerometer, force/torque) describe the state before the last integration, as
// in dm_control.
void run_synced_substeps(void* job) {
  auto* j = static_cast<SubstepJob*>(job);
  const mjModel* m = j->model;
  mjData* d = j->data;
  for (int i = 0; i < j->count; ++i) {
    if (m->opt.integrator == mjINT_RK4) {
      mj_forwardSkip(m, d, mjSTAGE_VEL, 0);
      mj_checkAcc(m, d);
      mj_RungeKutta(m, d, 4);
    } else {
      mj_step2(m, d);
    }
    mj_step1(m, d);
  }
}

void run_substeps(void* job) {
  auto* j = static_cast<SubstepJob*>(job);
  for (int i = 0; i < j->count; ++i) mj_step(j->model, j->data);
}
}  // namespace

StepResult Task::step(const Eigen::Ref<const Eigen::VectorXf>& action) {
  if (episode_over_) {
    throw std::logic_error(spec_.name + ": step() after the episode ended; call reset() first");
  }
  if (action.size() != spec_.action_dim) {
    throw std::invalid_argument(spec_.name + ": action has " + std::to_string(action.size()) +
                                " values, expected " + std::to_string(spec_.action_dim));
  }
  for (int i = 0; i < spec_.action_dim; ++i) {
    const double a = action[i];
    action_[i] = std::isfinite(a) ? std::clamp(a, -1.0, 1.0) : 0.0;
  }
  map_action(model_, action_.data(), data_->ctrl);

  StepResult result;
  const char* failure = nullptr;
  SubstepJob job{model_, data_, spec_.physics_substeps};
  for (int r = 0; r < action_repeat_; ++r) {
    if (!guarded_call(run_synced_substeps, &job)) {
      failure = last_mujoco_error();
    } else if (data_->warning[mjWARN_BADQPOS].number > 0 ||
               data_->warning[mjWARN_BADQVEL].number > 0 ||
               data_->warning[mjWARN_BADQACC].number > 0) {
      // MuJoCo found NaN/inf/huge values and reset the state itself: the episode is lost.
      failure = "MuJoCo reported NaN, Inf or a huge value in qpos/qvel/qacc";
    } else if (state_is_bad()) {
      failure = "NaN, Inf or a huge value in qpos/qvel/qacc";
    }
    if (failure != nullptr) break;
    result.reward += reward(action_);
    ++control_steps_;
    if (control_steps_ >= spec_.episode_steps) {
      result.truncated = true;
      break;
    }
  }
  ++step_;
  if (failure != nullptr) {
    result.unstable = true;
    report_instability(failure);
  }
  episode_over_ = result.episode_over();
  update_observation();
  return result;
}

bool Task::state_is_bad() const {
  for (int i = 0; i < model_->nq; ++i) {
    if (is_bad_value(data_->qpos[i])) return true;
  }
  for (int i = 0; i < model_->nv; ++i) {
    if (is_bad_value(data_->qvel[i]) || is_bad_value(data_->qacc[i])) return true;
  }
  return false;
}

void Task::report_instability(const char* reason) {
  std::fprintf(stderr,
               "ntk_sac: warning: task %s became unstable at control step %d (t = %.4f s): %s. "
               "The episode ends (StepResult::unstable); call reset().\n",
               spec_.name.c_str(), control_steps_, data_->time, reason);
}

void Task::update_observation() {
  write_observation(obs_d_.data());
  for (int i = 0; i < spec_.obs_dim; ++i) {
    const float v = static_cast<float>(obs_d_[i]);
    obs_[i] = std::isfinite(v) ? v : 0.0f;  // never hand NaN to a network after an instability
  }
}

const Image& Task::render(int width, int height) {
  if (!renderer_ || renderer_->width() != width || renderer_->height() != height) {
    renderer_.reset();
    RenderOptions options;
    options.width = width;
    options.height = height;
    renderer_ = std::make_unique<Renderer>(model_, options);
  }
  renderer_->render(data_, camera_id_, &frame_);
  return frame_;
}

void Task::forward() {
  if (!guarded([this] { mj_forward(model_, data_); })) {
    throw std::runtime_error(spec_.name + ": MuJoCo error in mj_forward: " + last_mujoco_error());
  }
}

void Task::physics_step(int count) {
  SubstepJob job{model_, data_, count};
  if (!guarded_call(run_substeps, &job)) {
    throw std::runtime_error(spec_.name + ": MuJoCo error in mj_step: " + last_mujoco_error());
  }
}

void Task::randomize_limited_and_rotational_joints(std::mt19937_64& rng) {
  tasks::randomize_limited_and_rotational_joints(model_, data_, rng);
}

namespace {
int lookup(const mjModel* model, mjtObj type, const char* kind, const char* name,
           const std::string& task) {
  const int id = mj_name2id(model, type, name);
  if (id < 0) {
    throw std::runtime_error(task + ": model has no " + kind + " named '" + name + "'");
  }
  return id;
}
}  // namespace

int Task::body(const char* name) const {
  return lookup(model_, mjOBJ_BODY, "body", name, spec_.name);
}
int Task::joint(const char* name) const {
  return lookup(model_, mjOBJ_JOINT, "joint", name, spec_.name);
}
int Task::site(const char* name) const {
  return lookup(model_, mjOBJ_SITE, "site", name, spec_.name);
}
int Task::geom(const char* name) const {
  return lookup(model_, mjOBJ_GEOM, "geom", name, spec_.name);
}
int Task::sensor(const char* name) const {
  return lookup(model_, mjOBJ_SENSOR, "sensor", name, spec_.name);
}
int Task::actuator(const char* name) const {
  return lookup(model_, mjOBJ_ACTUATOR, "actuator", name, spec_.name);
}

}  // namespace ntk_sac::tasks
