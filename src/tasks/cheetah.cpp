// DeepMind Control's cheetah domain: cheetah_run.
#include <limits>
#include <memory>
#include <random>
#include <string>

#include "domains.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRunSpeed = 10;  // m/s at which the reward saturates

class Cheetah final : public Task {
 public:
  Cheetah(TaskSpec spec, const TaskOptions& options) : Task(std::move(spec), options) {
    torso_vel_ = model_->sensor_adr[sensor("torso_subtreelinvel")];
  }

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    // Limited leg joints uniform in range, then let the model settle under gravity with zero
    // control so episodes start on the ground; the settling time is not part of the episode.
    for (int j = 0; j < model_->njnt; ++j) {
      if (model_->jnt_limited[j]) {
        data_->qpos[qpos_adr(j)] =
            uniform(rng, model_->jnt_range[2 * j], model_->jnt_range[2 * j + 1]);
      }
    }
    physics_step(kSettleSteps);
    data_->time = 0;
  }

  void write_observation(double* out) const override {
    for (int i = 1; i < model_->nq; ++i) *out++ = data_->qpos[i];  // all but rootx
    for (int i = 0; i < model_->nv; ++i) *out++ = data_->qvel[i];
  }

  double reward(const Eigen::VectorXd& /*action*/) const override {
    return tolerance(data_->sensordata[torso_vel_], kRunSpeed, kInf, kRunSpeed, Sigmoid::kLinear,
                     0);
  }

 private:
  static constexpr int kSettleSteps = 200;
  int torso_vel_ = 0;
};

}  // namespace

std::vector<detail::TaskEntry> detail::cheetah_tasks() {
  auto make = [](const TaskSpec& spec, const TaskOptions& options) -> std::unique_ptr<Task> {
    return std::make_unique<Cheetah>(spec, options);
  };
  return {{{"cheetah_run", "cheetah.xml", 17, 6, 0.01, 1, 1000, "side"}, make}};
}

}  // namespace ntk_sac::tasks
