// DeepMind Control's humanoid domain: humanoid_stand, humanoid_walk, humanoid_run.
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>

#include "domains.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kStandHeight = 1.4;  // head height (m) above which `standing` is 1
constexpr int kMaxInitAttempts = 10000;

class Humanoid final : public Task {
 public:
  Humanoid(TaskSpec spec, const TaskOptions& options, double move_speed)
      : Task(std::move(spec), options), move_speed_(move_speed) {
    torso_ = body("torso");
    head_ = body("head");
    // DMC's order: left then right, hand then foot.
    extremities_[0] = body("left_hand");
    extremities_[1] = body("left_foot");
    extremities_[2] = body("right_hand");
    extremities_[3] = body("right_foot");
    com_vel_ = model_->sensor_adr[sensor("torso_subtreelinvel")];
  }

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    // Random joint angles and root orientation until the body does not touch the floor or itself.
    for (int attempt = 0; attempt < kMaxInitAttempts; ++attempt) {
      randomize_limited_and_rotational_joints(rng);
      forward();
      if (data_->ncon == 0) return;
    }
    throw std::runtime_error("humanoid: no contact-free initial state found");
  }

  void write_observation(double* out) const override {
    for (int i = 7; i < model_->nq; ++i) *out++ = data_->qpos[i];  // joint angles
    *out++ = data_->xpos[3 * head_ + 2];
    // Hands and feet relative to the torso, in the torso frame: R^T (p - p_torso).
    const mjtNum* p0 = data_->xpos + 3 * torso_;
    const mjtNum* r = data_->xmat + 9 * torso_;
    for (int e : extremities_) {
      const mjtNum* p = data_->xpos + 3 * e;
      const double d[3] = {p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]};
      for (int c = 0; c < 3; ++c) *out++ = d[0] * r[c] + d[1] * r[3 + c] + d[2] * r[6 + c];
    }
    for (int c = 6; c < 9; ++c) *out++ = r[c];  // torso z row: zx, zy, zz
    for (int c = 0; c < 3; ++c) *out++ = data_->sensordata[com_vel_ + c];
    for (int i = 0; i < model_->nv; ++i) *out++ = data_->qvel[i];
  }

  double reward(const Eigen::VectorXd& /*action*/) const override {
    const double standing = tolerance(data_->xpos[3 * head_ + 2], kStandHeight, kInf,
                                      kStandHeight / 4, Sigmoid::kGaussian, 0.1);
    const double upright = tolerance(xmat(torso_, kZZ), 0.9, kInf, 1.9, Sigmoid::kLinear, 0);
    double small_control = 0;
    for (int i = 0; i < model_->nu; ++i) {
      small_control += tolerance(data_->ctrl[i], 0, 0, 1, Sigmoid::kQuadratic, 0);
    }
    small_control = (4 + small_control / model_->nu) / 5;
    const double vx = data_->sensordata[com_vel_];
    const double vy = data_->sensordata[com_vel_ + 1];
    double move;
    if (move_speed_ == 0) {
      move = (tolerance(vx, 0, 0, 2) + tolerance(vy, 0, 0, 2)) / 2;  // don't move
    } else {
      move = tolerance(std::hypot(vx, vy), move_speed_, kInf, move_speed_, Sigmoid::kLinear, 0);
      move = (5 * move + 1) / 6;
    }
    return small_control * standing * upright * move;
  }

 private:
  double move_speed_;
  int torso_ = 0;
  int head_ = 0;
  int extremities_[4] = {0, 0, 0, 0};
  int com_vel_ = 0;
};

}  // namespace

std::vector<detail::TaskEntry> detail::humanoid_tasks() {
  // 5 physics steps of 5 ms per 25 ms control step; move speeds 0 (stand), 1 and 10 m/s.
  // Pixels from DMC's camera 0, the tracking back view.
  auto spec = [](const char* name) {
    return TaskSpec{name, "humanoid.xml", 67, 21, 0.025, 5, 1000, "back"};
  };
  return {
      {spec("humanoid_stand"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Humanoid>(s, o, 0);
       }},
      {spec("humanoid_walk"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Humanoid>(s, o, 1);
       }},
      {spec("humanoid_run"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Humanoid>(s, o, 10);
       }},
  };
}

}  // namespace ntk_sac::tasks
