// Reacher easy/hard: touch a randomly placed target with the fingertip (sparse reward).
#include <cmath>

#include "domains.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {

namespace {

class Reacher : public Task {
 public:
  Reacher(const TaskSpec& spec, const TaskOptions& options, double target_size)
      : Task(spec, options),
        target_size_(target_size),
        shoulder_(qpos_adr(joint("shoulder"))),
        wrist_(qpos_adr(joint("wrist"))),
        target_(geom("target")),
        finger_(geom("finger")) {
    model_->geom_size[3 * target_] = target_size_;
  }

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    randomize_limited_and_rotational_joints(rng);  // shoulder U(-pi, pi), wrist U(+-160 deg)
    const double angle = uniform(rng, 0, 2 * M_PI);
    const double radius = uniform(rng, 0.05, 0.20);
    model_->geom_pos[3 * target_] = radius * std::sin(angle);
    model_->geom_pos[3 * target_ + 1] = radius * std::cos(angle);
  }

  // [shoulder, wrist, target - finger (x, y), shoulder velocity, wrist velocity]
  void write_observation(double* out) const override {
    out[0] = data_->qpos[shoulder_];
    out[1] = data_->qpos[wrist_];
    out[2] = data_->geom_xpos[3 * target_] - data_->geom_xpos[3 * finger_];
    out[3] = data_->geom_xpos[3 * target_ + 1] - data_->geom_xpos[3 * finger_ + 1];
    out[4] = data_->qvel[0];
    out[5] = data_->qvel[1];
  }

  double reward(const Eigen::VectorXd&) const override {
    const double dx = data_->geom_xpos[3 * target_] - data_->geom_xpos[3 * finger_];
    const double dy = data_->geom_xpos[3 * target_ + 1] - data_->geom_xpos[3 * finger_ + 1];
    const double radii = target_size_ + model_->geom_size[3 * finger_];
    return tolerance(std::hypot(dx, dy), 0, radii);
  }

 private:
  double target_size_;
  int shoulder_, wrist_, target_, finger_;
};

template <int kTargetSizeMillimetres>
std::unique_ptr<Task> make(const TaskSpec& spec, const TaskOptions& options) {
  return std::make_unique<Reacher>(spec, options, kTargetSizeMillimetres * 1e-3);
}

}  // namespace

std::vector<detail::TaskEntry> detail::reacher_tasks() {
  return {
      {{"reacher_easy", "reacher.xml", 6, 2, 0.02, 1, 1000, "fixed"}, make<50>},
      {{"reacher_hard", "reacher.xml", 6, 2, 0.02, 1, 1000, "fixed"}, make<15>},
  };
}

}  // namespace ntk_sac::tasks
