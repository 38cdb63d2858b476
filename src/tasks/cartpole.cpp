// Cartpole: balance (start upright) and swing-up (start hanging down), with the smooth reward.
#include "domains.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {

namespace {

class Cartpole : public Task {
 public:
  Cartpole(const TaskSpec& spec, const TaskOptions& options, bool swing_up)
      : Task(spec, options),
        swing_up_(swing_up),
        slider_(qpos_adr(joint("slider"))),
        hinge_(qpos_adr(joint("hinge_1"))),
        pole_(body("pole_1")) {}

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    if (swing_up_) {
      data_->qpos[slider_] = 0.01 * standard_normal(rng);
      data_->qpos[hinge_] = M_PI + 0.01 * standard_normal(rng);
    } else {
      data_->qpos[slider_] = uniform(rng, -0.1, 0.1);
      data_->qpos[hinge_] = uniform(rng, -0.034, 0.034);
    }
    for (int i = 0; i < model_->nv; ++i) data_->qvel[i] = 0.01 * standard_normal(rng);
  }

  // [cart x, pole zz, pole xz, cart velocity, pole angular velocity]
  void write_observation(double* out) const override {
    out[0] = data_->qpos[slider_];
    out[1] = xmat(pole_, kZZ);
    out[2] = xmat(pole_, kXZ);
    out[3] = data_->qvel[0];
    out[4] = data_->qvel[1];
  }

  double reward(const Eigen::VectorXd& action) const override {
    const double upright = (xmat(pole_, kZZ) + 1.0) / 2.0;
    const double centered = (1.0 + tolerance(data_->qpos[slider_], 0, 0, 2.0)) / 2.0;
    const double small_control =
        (4.0 + tolerance(action[0], 0, 0, 1.0, Sigmoid::kQuadratic, 0.0)) / 5.0;
    const double small_velocity = (1.0 + tolerance(data_->qvel[1], 0, 0, 5.0)) / 2.0;
    return upright * small_control * small_velocity * centered;
  }

 private:
  bool swing_up_;
  int slider_, hinge_, pole_;
};

template <bool kSwingUp>
std::unique_ptr<Task> make(const TaskSpec& spec, const TaskOptions& options) {
  return std::make_unique<Cartpole>(spec, options, kSwingUp);
}

}  // namespace

std::vector<detail::TaskEntry> detail::cartpole_tasks() {
  return {
      {{"cartpole_balance", "cartpole.xml", 5, 1, 0.01, 1, 1000, "fixed"}, make<false>},
      {{"cartpole_swingup", "cartpole.xml", 5, 1, 0.01, 1, 1000, "fixed"}, make<true>},
  };
}

}  // namespace ntk_sac::tasks
