// DeepMind Control's quadruped domain: quadruped_walk, quadruped_run.
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>

#include "domains.h"
#include "ntk_sac/tasks/mujoco_support.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxInitAttempts = 10000;
constexpr double kHeightStep = 0.01;  // m per attempt when lifting the body clear of the floor

class Quadruped final : public Task {
 public:
  Quadruped(TaskSpec spec, const TaskOptions& options, double desired_speed, double floor_size)
      : Task(std::move(spec), options), desired_speed_(desired_speed) {
    torso_ = body("torso");
    velocimeter_ = model_->sensor_adr[sensor("velocimeter")];
    accel_ = model_->sensor_adr[sensor("imu_accel")];
    gyro_ = model_->sensor_adr[sensor("imu_gyro")];
    const char* legs[4] = {"front_left", "front_right", "back_right", "back_left"};
    for (int i = 0; i < 4; ++i) {
      force_[i] = model_->sensor_adr[sensor(("force_toe_" + std::string(legs[i])).c_str())];
      torque_[i] = model_->sensor_adr[sensor(("torque_toe_" + std::string(legs[i])).c_str())];
    }
    for (int j = 0; j < model_->njnt; ++j) {
      if (model_->jnt_type[j] == mjJNT_HINGE) {
        hinge_qpos_.push_back(model_->jnt_qposadr[j]);
        hinge_qvel_.push_back(model_->jnt_dofadr[j]);
      }
    }
    root_qpos_ = model_->jnt_qposadr[joint("root")];
    // The floor only bounds what is drawn (planes collide everywhere). Keep about 40 render grid
    // cells per side whatever its size: a 100 m floor at the walk's spacing would be 200x200 cells.
    const int floor = geom("floor");
    const double cells = model_->geom_size[3 * floor] / model_->geom_size[3 * floor + 2];
    model_->geom_size[3 * floor] = model_->geom_size[3 * floor + 1] = floor_size;
    model_->geom_size[3 * floor + 2] = floor_size / cells;
  }

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    // Uniformly random orientation, joints at 0 (as mj_resetData left them), and the lowest
    // height on a 1 cm grid without contacts. Contacts depend on positions only, so kinematics
    // and collision detection suffice: a full mj_forward per attempt solves deep penetrations and
    // made a reset cost ~25 ms.
    mjtNum q[4];
    random_quaternion_gaussian(rng, q);
    data_->qpos[root_qpos_ + 0] = 0;
    data_->qpos[root_qpos_ + 1] = 0;
    for (int c = 0; c < 4; ++c) data_->qpos[root_qpos_ + 3 + c] = q[c];
    for (int attempt = 0; attempt < kMaxInitAttempts; ++attempt) {
      data_->qpos[root_qpos_ + 2] = attempt * kHeightStep;
      if (!guarded([this] {
            mj_kinematics(model_, data_);
            mj_collision(model_, data_);
          })) {
        throw std::runtime_error(name() +
                                 ": MuJoCo error in collision detection: " + last_mujoco_error());
      }
      if (data_->ncon == 0) return;
    }
    throw std::runtime_error("quadruped: no contact-free initial height found");
  }

  void write_observation(double* out) const override {
    // egocentric_state: hinge angles, hinge velocities, actuator activations.
    for (int a : hinge_qpos_) *out++ = data_->qpos[a];
    for (int a : hinge_qvel_) *out++ = data_->qvel[a];
    for (int i = 0; i < model_->na; ++i) *out++ = data_->act[i];
    for (int c = 0; c < 3; ++c) *out++ = data_->sensordata[velocimeter_ + c];
    *out++ = xmat(torso_, kZZ);
    for (int c = 0; c < 3; ++c) *out++ = data_->sensordata[accel_ + c];
    for (int c = 0; c < 3; ++c) *out++ = data_->sensordata[gyro_ + c];
    // Contact forces span orders of magnitude: arcsinh compresses them, keeping the sign.
    for (int a : force_)
      for (int c = 0; c < 3; ++c) *out++ = std::asinh(data_->sensordata[a + c]);
    for (int a : torque_)
      for (int c = 0; c < 3; ++c) *out++ = std::asinh(data_->sensordata[a + c]);
  }

  double reward(const Eigen::VectorXd& /*action*/) const override {
    const double upright = tolerance(xmat(torso_, kZZ), 1, kInf, 2, Sigmoid::kLinear, 0);
    const double move = tolerance(data_->sensordata[velocimeter_], desired_speed_, kInf,
                                  desired_speed_, Sigmoid::kLinear, 0.5);
    return upright * move;
  }

 private:
  double desired_speed_;
  int torso_ = 0;
  int root_qpos_ = 0;
  int velocimeter_ = 0;
  int accel_ = 0;
  int gyro_ = 0;
  int force_[4] = {0, 0, 0, 0};
  int torque_[4] = {0, 0, 0, 0};
  std::vector<int> hinge_qpos_;
  std::vector<int> hinge_qvel_;
};

}  // namespace

std::vector<detail::TaskEntry> detail::quadruped_tasks() {
  // 4 physics steps of 5 ms per 20 ms control step. Pixels: DMC's camera 2, `y` (the tracking
  // side view), which DrQ renders for quadruped; dmc2gym's default camera 0 is the distant
  // global view.
  // DMC sizes the floor to what the desired speed covers in 20 s: 10 m (walk), 100 m (run).
  auto spec = [](const char* name) {
    return TaskSpec{name, "quadruped.xml", 78, 12, 0.02, 4, 1000, "y"};
  };
  return {
      {spec("quadruped_walk"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Quadruped>(s, o, 0.5, 10);
       }},
      {spec("quadruped_run"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Quadruped>(s, o, 5, 100);
       }},
  };
}

}  // namespace ntk_sac::tasks
