// Finger spin (spin the spinner fast, one way) and turn easy/hard (bring its tip to a target).
#include <cmath>

#include "domains.h"

namespace ntk_sac::tasks {

namespace {

constexpr int kMaxInitAttempts = 1000;
constexpr double kSpinVelocity = 15;  // rad/s; the reward wants hinge velocity <= -15

class Finger : public Task {
 public:
  // target_radius 0: the spin task (no target in the observation or the scene).
  Finger(const TaskSpec& spec, const TaskOptions& options, double target_radius)
      : Task(spec, options),
        target_radius_(target_radius),
        proximal_(sensor("proximal")),
        distal_(sensor("distal")),
        proximal_velocity_(sensor("proximal_velocity")),
        distal_velocity_(sensor("distal_velocity")),
        hinge_velocity_(sensor("hinge_velocity")),
        tip_(sensor("tip")),
        target_(sensor("target")),
        spinner_(sensor("spinner")),
        touchtop_(sensor("touchtop")),
        touchbottom_(sensor("touchbottom")),
        target_site_(site("target")),
        hinge_dof_(dof_adr(joint("hinge"))),
        spinner_body_(body("spinner")),
        cap_(geom("cap1")) {
    if (spin()) {
      // As dm_control's Spin task: hide target and tip, and lower the spinner's damping so that
      // 15 rad/s is reachable (dm_control/suite/finger.py, Spin).
      model_->site_rgba[4 * target_site_ + 3] = 0;
      model_->site_rgba[4 * site("tip") + 3] = 0;
      model_->dof_damping[hinge_dof_] = 0.03;
    } else {
      model_->site_size[3 * target_site_] = target_radius_;
    }
  }

 protected:
  bool spin() const { return target_radius_ == 0; }

  void initialize_episode(std::mt19937_64& rng) override {
    if (!spin()) {
      // The target on the circle swept by the spinner's tip (radius: capsule radius + half-length).
      const double angle = uniform(rng, -M_PI, M_PI);
      const double radius = model_->geom_size[3 * cap_] + model_->geom_size[3 * cap_ + 1];
      const mjtNum* hinge = model_->body_pos + 3 * spinner_body_;  // child of the world
      model_->site_pos[3 * target_site_] = hinge[0] + radius * std::sin(angle);
      model_->site_pos[3 * target_site_ + 2] = hinge[2] + radius * std::cos(angle);
    }
    // Random finger and spinner angles, again until nothing touches.
    for (int attempt = 0; attempt < kMaxInitAttempts; ++attempt) {
      randomize_limited_and_rotational_joints(rng);
      forward();
      if (data_->ncon == 0) return;
    }
    throw std::runtime_error(name() + ": no contact-free initial state found");
  }

  // [proximal, distal, tip - spinner (x, z)], [3 joint velocities], log1p [touchtop, touchbottom];
  // turn only: target - spinner (x, z), distance from tip to target surface.
  void write_observation(double* out) const override {
    const mjtNum* tip = sensor_data(tip_);
    const mjtNum* spinner = sensor_data(spinner_);
    out[0] = sensor_data(proximal_)[0];
    out[1] = sensor_data(distal_)[0];
    out[2] = tip[0] - spinner[0];
    out[3] = tip[2] - spinner[2];
    out[4] = sensor_data(proximal_velocity_)[0];
    out[5] = sensor_data(distal_velocity_)[0];
    out[6] = sensor_data(hinge_velocity_)[0];
    out[7] = std::log1p(sensor_data(touchtop_)[0]);
    out[8] = std::log1p(sensor_data(touchbottom_)[0]);
    if (spin()) return;
    const mjtNum* target = sensor_data(target_);
    out[9] = target[0] - spinner[0];
    out[10] = target[2] - spinner[2];
    out[11] = distance_to_target();
  }

  double reward(const Eigen::VectorXd&) const override {
    if (spin()) return sensor_data(hinge_velocity_)[0] <= -kSpinVelocity ? 1.0 : 0.0;
    return distance_to_target() <= 0 ? 1.0 : 0.0;
  }

 private:
  double distance_to_target() const {
    const mjtNum* tip = sensor_data(tip_);
    const mjtNum* target = sensor_data(target_);
    return std::hypot(target[0] - tip[0], target[2] - tip[2]) - model_->site_size[3 * target_site_];
  }

  double target_radius_;
  int proximal_, distal_, proximal_velocity_, distal_velocity_, hinge_velocity_, tip_, target_,
      spinner_, touchtop_, touchbottom_, target_site_, hinge_dof_, spinner_body_, cap_;
};

template <int kTargetRadiusMillimetres>
std::unique_ptr<Task> make(const TaskSpec& spec, const TaskOptions& options) {
  return std::make_unique<Finger>(spec, options, kTargetRadiusMillimetres * 1e-3);
}

}  // namespace

std::vector<detail::TaskEntry> detail::finger_tasks() {
  return {
      {{"finger_spin", "finger.xml", 9, 2, 0.02, 2, 1000, "cam0"}, make<0>},
      {{"finger_turn_easy", "finger.xml", 12, 2, 0.02, 2, 1000, "cam0"}, make<70>},
      {{"finger_turn_hard", "finger.xml", 12, 2, 0.02, 2, 1000, "cam0"}, make<30>},
  };
}

}  // namespace ntk_sac::tasks
