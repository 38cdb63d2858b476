// Acrobot swing-up: bring the tip of an elbow-actuated double pendulum to a target above it.
#include "domains.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {

namespace {

constexpr double kTargetRadius = 0.2;

class Acrobot : public Task {
 public:
  Acrobot(const TaskSpec& spec, const TaskOptions& options)
      : Task(spec, options),
        shoulder_(qpos_adr(joint("shoulder"))),
        elbow_(qpos_adr(joint("elbow"))),
        upper_arm_(body("upper_arm")),
        lower_arm_(body("lower_arm")),
        tip_(site("tip")),
        target_(site("target")) {}

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    data_->qpos[shoulder_] = uniform(rng, -M_PI, M_PI);
    data_->qpos[elbow_] = uniform(rng, -M_PI, M_PI);
  }

  // [upper xz, lower xz, upper zz, lower zz, shoulder velocity, elbow velocity]
  void write_observation(double* out) const override {
    out[0] = xmat(upper_arm_, kXZ);
    out[1] = xmat(lower_arm_, kXZ);
    out[2] = xmat(upper_arm_, kZZ);
    out[3] = xmat(lower_arm_, kZZ);
    out[4] = data_->qvel[0];
    out[5] = data_->qvel[1];
  }

  double reward(const Eigen::VectorXd&) const override {
    const mjtNum* tip = data_->site_xpos + 3 * tip_;
    const mjtNum* target = data_->site_xpos + 3 * target_;
    return tolerance(mju_dist3(tip, target), 0, kTargetRadius, 1.0);
  }

 private:
  int shoulder_, elbow_, upper_arm_, lower_arm_, tip_, target_;
};

}  // namespace

std::vector<detail::TaskEntry> detail::acrobot_tasks() {
  return {
      {{"acrobot_swingup", "acrobot.xml", 6, 1, 0.01, 1, 1000, "fixed"},
       [](const TaskSpec& spec, const TaskOptions& options) -> std::unique_ptr<Task> {
         return std::make_unique<Acrobot>(spec, options);
       }},
  };
}

}  // namespace ntk_sac::tasks
