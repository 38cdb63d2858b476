// Pendulum swing-up: the sparse reward 1[cos(theta) >= cos(8 deg)].
#include <limits>

#include "domains.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {

namespace {

const double kCosineBound = std::cos(8.0 * M_PI / 180.0);

class Pendulum : public Task {
 public:
  Pendulum(const TaskSpec& spec, const TaskOptions& options)
      : Task(spec, options), hinge_(qpos_adr(joint("hinge"))), pole_(body("pole")) {}

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    data_->qpos[hinge_] = uniform(rng, -M_PI, M_PI);
  }

  // [pole zz, pole xz, angular velocity]
  void write_observation(double* out) const override {
    out[0] = xmat(pole_, kZZ);
    out[1] = xmat(pole_, kXZ);
    out[2] = data_->qvel[0];
  }

  double reward(const Eigen::VectorXd&) const override {
    // Upper bound +inf rather than 1: rounding can put zz a hair above 1.
    return tolerance(xmat(pole_, kZZ), kCosineBound, std::numeric_limits<double>::infinity());
  }

 private:
  int hinge_, pole_;
};

}  // namespace

std::vector<detail::TaskEntry> detail::pendulum_tasks() {
  return {
      {{"pendulum_swingup", "pendulum.xml", 3, 1, 0.02, 1, 1000, "fixed"},
       [](const TaskSpec& spec, const TaskOptions& options) -> std::unique_ptr<Task> {
         return std::make_unique<Pendulum>(spec, options);
       }},
  };
}

}  // namespace ntk_sac::tasks
