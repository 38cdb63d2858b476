// Ball in cup, catch: swing the tethered ball into the cup (sparse reward while it is inside).
#include <cmath>

#include "domains.h"

namespace ntk_sac::tasks {

namespace {

constexpr int kMaxInitAttempts = 1000;

class BallInCup : public Task {
 public:
  BallInCup(const TaskSpec& spec, const TaskOptions& options)
      : Task(spec, options),
        ball_x_(qpos_adr(joint("ball_x"))),
        ball_z_(qpos_adr(joint("ball_z"))),
        ball_(body("ball")),
        ball_geom_(geom("ball")),
        target_(site("target")) {}

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    // DMC's ranges are joint values on a ball body at z 0.2: the ball starts at world z 0.4-0.7,
    // about two thirds of the time above the cup's bottom. Redrawn until it does not penetrate.
    for (int attempt = 0; attempt < kMaxInitAttempts; ++attempt) {
      data_->qpos[ball_x_] = uniform(rng, -0.2, 0.2);
      data_->qpos[ball_z_] = uniform(rng, 0.2, 0.5);
      forward();
      if (data_->ncon == 0) return;
    }
    throw std::runtime_error(name() + ": no penetration-free initial state found");
  }

  // qpos then qvel: [cup_x, cup_z, ball_x, ball_z] each (joint values, DMC's frame).
  void write_observation(double* out) const override {
    for (int i = 0; i < 4; ++i) out[i] = data_->qpos[i];
    for (int i = 0; i < 4; ++i) out[4 + i] = data_->qvel[i];
  }

  // 1 while the ball's centre is inside the target box shrunk by the ball radius.
  double reward(const Eigen::VectorXd&) const override {
    const mjtNum* target = data_->site_xpos + 3 * target_;
    const mjtNum* ball = data_->xpos + 3 * ball_;
    const mjtNum* half_size = model_->site_size + 3 * target_;
    const double ball_radius = model_->geom_size[3 * ball_geom_];
    const bool inside_x = std::fabs(ball[0] - target[0]) < half_size[0] - ball_radius;
    const bool inside_z = std::fabs(ball[2] - target[2]) < half_size[2] - ball_radius;
    return inside_x && inside_z ? 1.0 : 0.0;
  }

 private:
  int ball_x_, ball_z_, ball_, ball_geom_, target_;
};

}  // namespace

std::vector<detail::TaskEntry> detail::ball_in_cup_tasks() {
  return {
      {{"ball_in_cup_catch", "ball_in_cup.xml", 8, 2, 0.02, 10, 1000, "cam0"},
       [](const TaskSpec& spec, const TaskOptions& options) -> std::unique_ptr<Task> {
         return std::make_unique<BallInCup>(spec, options);
       }},
  };
}

}  // namespace ntk_sac::tasks
