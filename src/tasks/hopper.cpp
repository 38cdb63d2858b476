// DeepMind Control's hopper domain: hopper_stand, hopper_hop.
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>

#include "domains.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kStandHeight = 0.6;  // torso above foot (m) that counts as standing
constexpr double kHopSpeed = 2;       // m/s at which the hop reward saturates

class Hopper final : public Task {
 public:
  Hopper(TaskSpec spec, const TaskOptions& options, bool hopping)
      : Task(std::move(spec), options), hopping_(hopping) {
    torso_ = body("torso");
    foot_ = body("foot");
    torso_vel_ = model_->sensor_adr[sensor("torso_subtreelinvel")];
    touch_toe_ = model_->sensor_adr[sensor("touch_toe")];
    touch_heel_ = model_->sensor_adr[sensor("touch_heel")];
  }

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    randomize_limited_and_rotational_joints(rng);
  }

  void write_observation(double* out) const override {
    for (int i = 1; i < model_->nq; ++i) *out++ = data_->qpos[i];  // all but rootx
    for (int i = 0; i < model_->nv; ++i) *out++ = data_->qvel[i];
    // Touch forces span orders of magnitude: log1p compresses them.
    *out++ = std::log1p(data_->sensordata[touch_toe_]);
    *out++ = std::log1p(data_->sensordata[touch_heel_]);
  }

  double reward(const Eigen::VectorXd& /*action*/) const override {
    // Height of the torso's centre of mass above the foot's.
    const double height = data_->xipos[3 * torso_ + 2] - data_->xipos[3 * foot_ + 2];
    const double standing = tolerance(height, kStandHeight, 2);
    if (hopping_) {
      const double speed = data_->sensordata[torso_vel_];
      return standing * tolerance(speed, kHopSpeed, kInf, kHopSpeed / 2, Sigmoid::kLinear, 0.5);
    }
    double small_control = 0;
    for (int i = 0; i < model_->nu; ++i) {
      small_control += tolerance(data_->ctrl[i], 0, 0, 1, Sigmoid::kQuadratic, 0);
    }
    small_control = (small_control / model_->nu + 4) / 5;
    return standing * small_control;
  }

 private:
  bool hopping_;
  int torso_ = 0;
  int foot_ = 0;
  int torso_vel_ = 0;
  int touch_toe_ = 0;
  int touch_heel_ = 0;
};

}  // namespace

std::vector<detail::TaskEntry> detail::hopper_tasks() {
  // 4 physics steps of 5 ms per 20 ms control step.
  auto spec = [](const char* name) {
    return TaskSpec{name, "hopper.xml", 15, 4, 0.02, 4, 1000, "cam0"};
  };
  return {
      {spec("hopper_stand"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Hopper>(s, o, false);
       }},
      {spec("hopper_hop"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Hopper>(s, o, true);
       }},
  };
}

}  // namespace ntk_sac::tasks
