// Task behaviour: dimensions, episode protocol, rewards, seeding, action mapping, instability.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <stdexcept>
#include <string>

#include "ntk_sac/support/allocation_counter.h"
#include "ntk_sac/tasks/mujoco_support.h"
#include "ntk_sac/tasks/task.h"
#include "ntk_sac/tasks/tolerance.h"

namespace ntk_sac::tasks {
namespace {

namespace fs = std::filesystem;

// Dimensions and timing of each domain as dm_control's suite defines them (suite/*.py).
struct Expected {
  int obs_dim, action_dim;
  double control_timestep;
  int substeps;
};
const std::map<std::string, Expected>& expected_by_domain() {
  static const std::map<std::string, Expected> table = {
      {"acrobot", {6, 1, 0.01, 1}},     {"ball_in_cup", {8, 2, 0.02, 10}},
      {"cartpole", {5, 1, 0.01, 1}},    {"cheetah", {17, 6, 0.01, 1}},
      {"finger", {12, 2, 0.02, 2}},     {"hopper", {15, 4, 0.02, 4}},
      {"humanoid", {67, 21, 0.025, 5}}, {"pendulum", {3, 1, 0.02, 1}},
      {"quadruped", {78, 12, 0.02, 4}}, {"reacher", {6, 2, 0.02, 1}},
      {"walker", {24, 6, 0.025, 10}},
  };
  return table;
}

Expected expected_for(const std::string& task) {
  if (task == "finger_spin") return {9, 2, 0.02, 2};  // position 4, velocity 3, touch 2
  for (const auto& [domain, expected] : expected_by_domain()) {
    if (task.rfind(domain + "_", 0) == 0) return expected;
  }
  ADD_FAILURE() << "no documented dimensions for task " << task;
  return {};
}

Eigen::VectorXf random_action(std::mt19937_64& rng, int dim) {
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Eigen::VectorXf a(dim);
  for (int i = 0; i < dim; ++i) a[i] = u(rng);
  return a;
}

std::string temp_dir(const std::string& name) {
  fs::path dir =
      fs::temp_directory_path() / ("ntk_sac_test_" + name + "_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir.string();
}

TEST(Registry, SmallDomainTasksArePresent) {
  const auto names = task_names();
  for (const char* name :
       {"acrobot_swingup", "ball_in_cup_catch", "cartpole_balance", "cartpole_swingup",
        "finger_spin", "finger_turn_easy", "finger_turn_hard", "pendulum_swingup", "reacher_easy",
        "reacher_hard"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  }
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
}

TEST(Registry, EveryTaskHasTheDocumentedDimensions) {
  for (const TaskSpec& spec : task_specs()) {
    SCOPED_TRACE(spec.name);
    const Expected e = expected_for(spec.name);
    EXPECT_EQ(spec.obs_dim, e.obs_dim);
    EXPECT_EQ(spec.action_dim, e.action_dim);
    EXPECT_DOUBLE_EQ(spec.control_timestep, e.control_timestep);
    EXPECT_EQ(spec.physics_substeps, e.substeps);
    EXPECT_EQ(spec.episode_steps, 1000);
    auto task = make_task(spec.name);
    EXPECT_EQ(task->observation().size(), e.obs_dim);
    EXPECT_EQ(task->model()->nu, e.action_dim);
    EXPECT_NEAR(task->model()->opt.timestep * spec.physics_substeps, e.control_timestep, 1e-12);
    EXPECT_GE(task->camera_id(), 0);
    EXPECT_EQ(task->episode_length(), 1000);
  }
}

TEST(Registry, UnknownTaskListsTheValidNames) {
  try {
    make_task("cartpole_juggle");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("cartpole_juggle"), std::string::npos) << message;
    EXPECT_NE(message.find("valid tasks"), std::string::npos) << message;
    for (const auto& name : task_names()) EXPECT_NE(message.find(name), std::string::npos) << name;
  }
  EXPECT_THROW(task_spec("nope"), std::invalid_argument);
}

TEST(Registry, ModelThatFailsToLoadNamesFileAndMujocoMessage) {
  const std::string dir = temp_dir("badmodel");
  std::ofstream(dir + "/cartpole.xml") << "<mujoco><worldbody><body><joint/><geom size='.1' "
                                          "mass='0'/></body></worldbody></mujoco>";
  TaskOptions options;
  options.model_dir = dir;
  try {
    make_task("cartpole_swingup", options);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(dir + "/cartpole.xml"), std::string::npos) << message;
    EXPECT_NE(message.find("mass and inertia"), std::string::npos) << message;  // MuJoCo's text
  }
  options.model_dir = dir + "/missing";
  EXPECT_THROW(make_task("pendulum_swingup", options), std::runtime_error);
  fs::remove_all(dir);
}

TEST(Registry, ModelDirectoryFromEnvironment) {
  const std::string before = models_directory();
  EXPECT_TRUE(fs::exists(before + "/cartpole.xml")) << before;
  setenv("NTK_SAC_MODEL_DIR", "/some/where", 1);
  EXPECT_EQ(models_directory(), "/some/where");
  unsetenv("NTK_SAC_MODEL_DIR");
  EXPECT_EQ(models_directory(), before);
}

// One full random episode per task: rewards in [0, 1], finite observations, and the episode ends
// by truncation exactly at step 1000, never by termination.
TEST(Episodes, RandomRolloutsHaveBoundedRewardsAndEndByTruncation) {
  for (const std::string& name : task_names()) {
    SCOPED_TRACE(name);
    auto task = make_task(name);
    task->reset(7);
    std::mt19937_64 rng(3);
    double reward_sum = 0;
    for (int t = 0; t < task->episode_length(); ++t) {
      const StepResult r = task->step(random_action(rng, task->action_dim()));
      ASSERT_FALSE(r.unstable) << "step " << t;
      ASSERT_FALSE(r.terminal) << "step " << t;
      ASSERT_GE(r.reward, 0.0);
      ASSERT_LE(r.reward, 1.0);
      ASSERT_EQ(r.truncated, t == task->episode_length() - 1) << "step " << t;
      ASSERT_TRUE(task->observation().allFinite());
      reward_sum += r.reward;
    }
    EXPECT_TRUE(task->episode_over());
    EXPECT_THROW(task->step(Eigen::VectorXf::Zero(task->action_dim())), std::logic_error);
    EXPECT_NO_THROW(task->reset());
    EXPECT_FALSE(task->episode_over());
    RecordProperty(name, std::to_string(reward_sum));
  }
}

std::vector<Eigen::VectorXf> trajectory(Task& task, std::uint64_t seed, int steps) {
  task.reset(seed);
  std::mt19937_64 rng(seed + 100);
  std::vector<Eigen::VectorXf> obs{task.observation()};
  for (int t = 0; t < steps; ++t) {
    task.step(random_action(rng, task.action_dim()));
    obs.push_back(task.observation());
  }
  return obs;
}

bool bitwise_equal(const std::vector<Eigen::VectorXf>& a, const std::vector<Eigen::VectorXf>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].size() != b[i].size() ||
        std::memcmp(a[i].data(), b[i].data(), sizeof(float) * a[i].size()) != 0) {
      return false;
    }
  }
  return true;
}

TEST(Seeding, SameSeedSameEpisodeBitForBit) {
  for (const char* name : {"finger_turn_hard", "ball_in_cup_catch", "reacher_hard",
                           "cartpole_swingup", "acrobot_swingup"}) {
    SCOPED_TRACE(name);
    auto a = make_task(name);
    auto b = make_task(name);
    const auto first = trajectory(*a, 11, 300);
    const auto second = trajectory(*b, 11, 300);
    EXPECT_TRUE(bitwise_equal(first, second));
    // The same task object, reset with the seed again after other episodes.
    trajectory(*a, 5, 50);
    EXPECT_TRUE(bitwise_equal(trajectory(*a, 11, 300), first));
    // A different seed gives a different initial state.
    const auto other = trajectory(*b, 12, 300);
    EXPECT_FALSE(bitwise_equal(first, other));
    EXPECT_NE(first[0], other[0]);
  }
}

TEST(Seeding, ResetWithoutSeedContinuesTheGenerator) {
  auto task = make_task("pendulum_swingup");
  task->reset(1);
  const Eigen::VectorXf first = task->observation();
  task->reset();
  EXPECT_NE(task->observation(), first);
  task->reset(1);
  EXPECT_EQ(task->observation(), first);
}

TEST(ActionRepeat, SumsRewardsAndShortensTheEpisode) {
  TaskOptions options;
  options.action_repeat = 4;
  auto repeated = make_task("cartpole_swingup", options);
  auto single = make_task("cartpole_swingup");
  EXPECT_EQ(repeated->episode_length(), 250);
  repeated->reset(3);
  single->reset(3);
  std::mt19937_64 rng(9);
  for (int t = 0; t < 250; ++t) {
    const Eigen::VectorXf a = random_action(rng, 1);
    const StepResult r = repeated->step(a);
    double sum = 0;
    StepResult s;
    for (int k = 0; k < 4; ++k) {
      s = single->step(a);
      sum += s.reward;
    }
    ASSERT_EQ(r.reward, sum) << t;  // same additions in the same order
    ASSERT_EQ(repeated->observation(), single->observation()) << t;
    ASSERT_EQ(r.truncated, t == 249);
    ASSERT_EQ(s.truncated, t == 249);
  }
  // 1000 is not a multiple of 3: the last agent step has one control step.
  options.action_repeat = 3;
  auto three = make_task("pendulum_swingup", options);
  EXPECT_EQ(three->episode_length(), 334);
  StepResult r;
  int steps = 0;
  while (!r.episode_over()) {
    r = three->step(Eigen::VectorXf::Zero(1));
    ++steps;
  }
  EXPECT_EQ(steps, 334);
  EXPECT_EQ(three->control_step_count(), 1000);
}

// The smooth cartpole reward of dm_control's suite/cartpole.py, recomputed from the state after
// every step.
TEST(Rewards, CartpoleMatchesItsFormula) {
  for (const char* name : {"cartpole_swingup", "cartpole_balance"}) {
    auto task = make_task(name);
    task->reset(21);
    std::mt19937_64 rng(4);
    for (int t = 0; t < 500; ++t) {
      Eigen::VectorXf a = random_action(rng, 1);
      if (t % 50 == 0) a[0] = 1.5f;  // clipped to 1: small_control = 4/5
      const StepResult r = task->step(a);
      const mjData* d = task->data();
      const double x = d->qpos[0], theta = d->qpos[1], theta_dot = d->qvel[1];
      const double u = std::clamp(static_cast<double>(a[0]), -1.0, 1.0);
      const double gauss = std::sqrt(-2 * std::log(0.1));
      const double upright = (std::cos(theta) + 1) / 2;
      const double centered = (1 + std::exp(-0.5 * std::pow(x / 2 * gauss, 2))) / 2;
      const double small_control = (4 + (std::abs(u) < 1 ? 1 - u * u : 0)) / 5;
      const double small_velocity = (1 + std::exp(-0.5 * std::pow(theta_dot / 5 * gauss, 2))) / 2;
      ASSERT_NEAR(r.reward, upright * centered * small_control * small_velocity, 1e-9) << t;
      // The observation is [x, cos, sin, x_dot, theta_dot] of the same state.
      ASSERT_NEAR(task->observation()[1], std::cos(theta), 1e-6);
      ASSERT_NEAR(task->observation()[2], std::sin(theta), 1e-6);
    }
  }
}

TEST(Rewards, CartpoleInitialStates) {
  auto swingup = make_task("cartpole_swingup");
  auto balance = make_task("cartpole_balance");
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    swingup->reset(seed);
    balance->reset(seed);
    EXPECT_NEAR(swingup->data()->qpos[1], M_PI, 0.06);  // pi + 0.01 N
    EXPECT_LT(std::abs(balance->data()->qpos[1]), 0.034 + 1e-12);
    EXPECT_LT(std::abs(balance->data()->qpos[0]), 0.1 + 1e-12);
  }
}

TEST(Rewards, FingerSpinRewardsFastNegativeSpin) {
  auto task = make_task("finger_spin");
  const int hinge = mj_name2id(task->model(), mjOBJ_JOINT, "hinge");
  const int dof = task->model()->jnt_dofadr[hinge];
  task->reset(2);
  task->data()->qvel[dof] = -20;
  EXPECT_EQ(task->step(Eigen::VectorXf::Zero(2)).reward, 1.0);
  task->reset(2);
  task->data()->qvel[dof] = 20;
  EXPECT_EQ(task->step(Eigen::VectorXf::Zero(2)).reward, 0.0);
}

TEST(Rewards, ReacherRewardsTouchingTheTarget) {
  auto task = make_task("reacher_easy");
  const mjModel* m = task->model();
  const int target = mj_name2id(m, mjOBJ_GEOM, "target");
  const int finger = mj_name2id(m, mjOBJ_GEOM, "finger");
  task->reset(5);
  // Move the target onto the finger: the observed finger-to-target vector vanishes, reward 1.
  auto* model = const_cast<mjModel*>(m);
  model->geom_pos[3 * target] = task->data()->geom_xpos[3 * finger];
  model->geom_pos[3 * target + 1] = task->data()->geom_xpos[3 * finger + 1];
  EXPECT_EQ(task->step(Eigen::VectorXf::Zero(2)).reward, 1.0);
  model->geom_pos[3 * target] += 0.2;
  EXPECT_EQ(task->step(Eigen::VectorXf::Zero(2)).reward, 0.0);
}

// A task on a test model with asymmetric and unlimited actuators.
class ActuatorTask : public Task {
 public:
  using Task::Task;

 protected:
  void initialize_episode(std::mt19937_64&) override {}
  void write_observation(double* out) const override { out[0] = data_->qpos[0]; }
  double reward(const Eigen::VectorXd&) const override { return 0; }
};

TEST(Actions, MappedLinearlyOntoAsymmetricCtrlRanges) {
  const std::string dir = temp_dir("actuators");
  std::ofstream(dir + "/actuators.xml") << R"(
<mujoco>
  <worldbody>
    <camera name="cam"/>
    <body><joint name="j" type="slide"/><geom type="sphere" size=".1"/></body>
  </worldbody>
  <actuator>
    <motor joint="j" ctrllimited="true" ctrlrange="-1 3"/>
    <motor joint="j" ctrllimited="true" ctrlrange="0 .5"/>
    <motor joint="j" ctrllimited="true" ctrlrange="-.8 -.2"/>
    <motor joint="j" ctrllimited="false"/>
  </actuator>
</mujoco>)";
  TaskSpec spec{"actuators", "actuators.xml", 1, 4, 0.002, 1, 10, "cam"};
  TaskOptions options;
  options.model_dir = dir;
  ActuatorTask task(spec, options);
  task.reset(0);
  const auto ctrl_after = [&](Eigen::Vector4f action) {
    task.step(action);
    return Eigen::Vector4d(task.data()->ctrl[0], task.data()->ctrl[1], task.data()->ctrl[2],
                           task.data()->ctrl[3]);
  };
  EXPECT_TRUE(ctrl_after({-1, -1, -1, -1}).isApprox(Eigen::Vector4d(-1, 0, -.8, -1)));
  EXPECT_TRUE(ctrl_after({1, 1, 1, 1}).isApprox(Eigen::Vector4d(3, .5, -.2, 1)));
  EXPECT_TRUE(ctrl_after({0, 0, 0, 0}).isApprox(Eigen::Vector4d(1, .25, -.5, 0)));
  EXPECT_TRUE(
      ctrl_after({0.5f, -0.5f, 0.25f, 0.3f}).isApprox(Eigen::Vector4d(2, .125, -.425, 0.3f), 1e-6));
  // Out of range is clipped, NaN becomes 0 (the middle of the range).
  const float nan = std::nanf("");
  EXPECT_TRUE(ctrl_after({7, -7, nan, 2}).isApprox(Eigen::Vector4d(3, 0, -.5, 1)));
  EXPECT_THROW(task.step(Eigen::VectorXf::Zero(3)), std::invalid_argument);
  fs::remove_all(dir);
}

TEST(Actions, ModelsUseTheirWholeCtrlRange) {
  // Every small-domain actuator is limited, so [-1, 1] spans exactly its ctrlrange.
  for (const char* name : {"acrobot_swingup", "ball_in_cup_catch", "cartpole_swingup",
                           "finger_spin", "pendulum_swingup", "reacher_easy"}) {
    auto task = make_task(name);
    for (int i = 0; i < task->model()->nu; ++i) {
      EXPECT_TRUE(task->model()->actuator_ctrllimited[i]) << name << " actuator " << i;
    }
    task->step(Eigen::VectorXf::Constant(task->action_dim(), 1.f));
    for (int i = 0; i < task->model()->nu; ++i) {
      EXPECT_EQ(task->data()->ctrl[i], task->model()->actuator_ctrlrange[2 * i + 1]) << name;
    }
  }
}

// Instability: NaN or a huge value injected into the state ends the episode with `unstable`, a
// warning on stderr and finite observations; the next reset works and the process lives on.
TEST(Instability, InjectedBadStateEndsTheEpisodeAndResetRecovers) {
  struct Case {
    const char* task;
    const char* what;
  };
  for (const Case c :
       {Case{"cartpole_swingup", "nan_qvel"}, Case{"finger_turn_hard", "huge_qvel"},
        Case{"ball_in_cup_catch", "huge_force"}, Case{"acrobot_swingup", "nan_qpos"}}) {
    SCOPED_TRACE(std::string(c.task) + " " + c.what);
    auto task = make_task(c.task);
    task->reset(1);
    for (int t = 0; t < 5; ++t) task->step(Eigen::VectorXf::Zero(task->action_dim()));
    mjData* d = task->data();
    const std::string what = c.what;
    if (what == "nan_qvel") d->qvel[0] = std::nan("");
    if (what == "huge_qvel") d->qvel[0] = 1e30;
    if (what == "huge_force") d->qfrc_applied[0] = 1e300;
    if (what == "nan_qpos") d->qpos[1] = std::nan("");
    testing::internal::CaptureStderr();
    const StepResult r = task->step(Eigen::VectorXf::Zero(task->action_dim()));
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_TRUE(r.unstable);
    EXPECT_FALSE(r.terminal);
    EXPECT_FALSE(r.truncated);
    EXPECT_TRUE(r.episode_over());
    EXPECT_TRUE(std::isfinite(r.reward));
    EXPECT_TRUE(task->episode_over());
    EXPECT_TRUE(task->observation().allFinite());
    EXPECT_NE(err.find("unstable"), std::string::npos) << err;
    EXPECT_NE(err.find(c.task), std::string::npos) << err;
    EXPECT_THROW(task->step(Eigen::VectorXf::Zero(task->action_dim())), std::logic_error);
    d->qfrc_applied[0] = 0;  // the injected force is ours, not part of the state reset clears
    task->reset(1);
    for (int t = 0; t < 20; ++t) {
      const StepResult ok = task->step(Eigen::VectorXf::Zero(task->action_dim()));
      ASSERT_FALSE(ok.unstable) << t;
      ASSERT_TRUE(task->observation().allFinite());
    }
  }
  EXPECT_FALSE(fs::exists("MUJOCO_LOG.TXT"));
}

TEST(Instability, MujocoErrorsAreCaughtNotFatal) {
  install_mujoco_handlers();
  EXPECT_FALSE(guarded([] { mju_error("deliberate test error"); }));
  EXPECT_NE(std::string(last_mujoco_error()).find("deliberate test error"), std::string::npos);
  // Nested guards unwind to the innermost one only.
  bool inner_failed = false;
  EXPECT_TRUE(guarded([&] { inner_failed = !guarded([] { mju_error_i("inner %d", 1); }); }));
  EXPECT_TRUE(inner_failed);
  // A warning prints once per kind.
  testing::internal::CaptureStderr();
  for (int i = 0; i < 3; ++i) mju_warning_i("test warning number %d", i);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err.find("test warning number"), err.rfind("test warning number")) << err;
  EXPECT_NE(err.find("test warning number 0"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists("MUJOCO_LOG.TXT"));
}

TEST(Step, AllocatesNothingOnTheHotPath) {
  // Every malloc of the process is counted (ntk_sac_allocation_counter), Eigen's included.
  for (const std::string& name : task_names()) {
    auto task = make_task(name);
    const Eigen::VectorXf action = Eigen::VectorXf::Constant(task->action_dim(), 0.3f);
    task->step(action);
    const auto allocations = support::allocations_during([&] {
      for (int t = 0; t < 200; ++t) task->step(action);
    });
    EXPECT_EQ(allocations, 0u) << name;
  }
}

}  // namespace
}  // namespace ntk_sac::tasks
