// DeepMind Control's walker domain: walker_stand, walker_walk, walker_run.
#include <limits>
#include <memory>
#include <random>
#include <string>

#include "domains.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kStandHeight = 1.2;  // torso height (m) above which `standing` is 1

class Walker final : public Task {
 public:
  Walker(TaskSpec spec, const TaskOptions& options, double move_speed)
      : Task(std::move(spec), options), move_speed_(move_speed) {
    torso_ = body("torso");
    torso_vel_ = model_->sensor_adr[sensor("torso_subtreelinvel")];
  }

 protected:
  void initialize_episode(std::mt19937_64& rng) override {
    randomize_limited_and_rotational_joints(rng);
  }

  void write_observation(double* out) const override {
    // xx and xz of every body but the world: the planar orientation of each segment.
    for (int b = 1; b < model_->nbody; ++b) {
      *out++ = xmat(b, kXX);
      *out++ = xmat(b, kXZ);
    }
    *out++ = data_->xpos[3 * torso_ + 2];
    for (int i = 0; i < model_->nv; ++i) *out++ = data_->qvel[i];
  }

  double reward(const Eigen::VectorXd& /*action*/) const override {
    const double standing = tolerance(data_->xpos[3 * torso_ + 2], kStandHeight, kInf,
                                      kStandHeight / 2, Sigmoid::kGaussian, 0.1);
    const double upright = (1 + xmat(torso_, kZZ)) / 2;
    const double stand = (3 * standing + upright) / 4;
    if (move_speed_ == 0) return stand;
    const double move = tolerance(data_->sensordata[torso_vel_], move_speed_, kInf, move_speed_ / 2,
                                  Sigmoid::kLinear, 0.5);
    return stand * (5 * move + 1) / 6;
  }

 private:
  double move_speed_;
  int torso_ = 0;
  int torso_vel_ = 0;
};

}  // namespace

std::vector<detail::TaskEntry> detail::walker_tasks() {
  // 10 physics steps of 2.5 ms per 25 ms control step; move speeds 0 (stand), 1 and 8 m/s.
  auto spec = [](const char* name) {
    return TaskSpec{name, "walker.xml", 24, 6, 0.025, 10, 1000, "side"};
  };
  return {
      {spec("walker_stand"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Walker>(s, o, 0);
       }},
      {spec("walker_walk"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Walker>(s, o, 1);
       }},
      {spec("walker_run"),
       [](const TaskSpec& s, const TaskOptions& o) -> std::unique_ptr<Task> {
         return std::make_unique<Walker>(s, o, 8);
       }},
  };
}

}  // namespace ntk_sac::tasks
