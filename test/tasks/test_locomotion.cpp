// Locomotion tasks (cheetah, walker, hopper, humanoid, quadruped) against the DMC facts: model
// dimensions and parameters, observation layout, rewards recomputed here from the simulator state
// with their closed forms, initial states, action mapping and determinism.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "ntk_sac/tasks/task.h"

namespace ntk_sac::tasks {
namespace {

constexpr double kDeg = M_PI / 180;

struct Facts {
  const char* name;
  int obs, act, nq, nv, substeps;
  double timestep, control_timestep;
};

const Facts kFacts[] = {
    {"cheetah_run", 17, 6, 9, 9, 1, 0.01, 0.01},
    {"walker_stand", 24, 6, 9, 9, 10, 0.0025, 0.025},
    {"walker_walk", 24, 6, 9, 9, 10, 0.0025, 0.025},
    {"walker_run", 24, 6, 9, 9, 10, 0.0025, 0.025},
    {"hopper_stand", 15, 4, 7, 7, 4, 0.005, 0.02},
    {"hopper_hop", 15, 4, 7, 7, 4, 0.005, 0.02},
    {"humanoid_stand", 67, 21, 28, 27, 5, 0.005, 0.025},
    {"humanoid_walk", 67, 21, 28, 27, 5, 0.005, 0.025},
    {"humanoid_run", 67, 21, 28, 27, 5, 0.005, 0.025},
    {"quadruped_walk", 78, 12, 23, 22, 4, 0.005, 0.02},
    {"quadruped_run", 78, 12, 23, 22, 4, 0.005, 0.02},
};

double clip01(double x) { return std::min(1.0, std::max(0.0, x)); }
double total_mass(const mjModel* m) {
  double mass = 0;
  for (int b = 0; b < m->nbody; ++b) mass += m->body_mass[b];
  return mass;
}
int id(const mjModel* m, mjtObj type, const char* name) {
  const int i = mj_name2id(m, type, name);
  EXPECT_GE(i, 0) << name;
  return std::max(i, 0);
}
// Gaussian tolerance with value 0.1 at the margin has the closed form 0.1^(d^2).
double gaussian01(double distance, double margin) {
  return std::pow(0.1, std::pow(distance / margin, 2));
}
// Linear velocity of a body's subtree centre of mass, by MuJoCo's mj_subtreeVel on a copy of the
// state (not through the task's sensor).
struct Scratch {
  explicit Scratch(const mjModel* m) : model(m), data(mj_makeData(m)) {}
  ~Scratch() { mj_deleteData(data); }
  const mjModel* model;
  mjData* data;
  void subtree_linvel(const mjData* src, int body, double out[3]) {
    mj_copyData(data, model, src);
    mj_subtreeVel(model, data);
    for (int c = 0; c < 3; ++c) out[c] = data->subtree_linvel[3 * body + c];
  }
};

Eigen::VectorXf random_action(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<float> u(-1, 1);
  Eigen::VectorXf a(n);
  for (int i = 0; i < n; ++i) a[i] = u(rng);
  return a;
}

// Steps `steps` random actions from several seeds; checks each reward against `expected`, the
// closed form computed by the test from the state after the step.
void check_rewards(const std::string& name, int steps,
                   const std::function<double(const Task&, Scratch&)>& expected,
                   double* max_reward = nullptr) {
  auto task = make_task(name);
  Scratch scratch(task->model());
  std::mt19937_64 rng(123);
  double best = 0;
  for (std::uint64_t seed : {1, 2}) {
    task->reset(seed);
    for (int k = 0; k < steps; ++k) {
      const StepResult r = task->step(random_action(rng, task->action_dim()));
      ASSERT_FALSE(r.unstable) << name;
      ASSERT_GE(r.reward, 0.0) << name;
      ASSERT_LE(r.reward, 1.0) << name;
      ASSERT_NEAR(r.reward, expected(*task, scratch), 1e-9) << name << " step " << k;
      best = std::max(best, r.reward);
    }
  }
  if (max_reward) *max_reward = best;
}

TEST(Locomotion, DimensionsAndTimesteps) {
  for (const Facts& f : kFacts) {
    SCOPED_TRACE(f.name);
    const TaskSpec spec = task_spec(f.name);
    EXPECT_EQ(spec.obs_dim, f.obs);
    EXPECT_EQ(spec.action_dim, f.act);
    EXPECT_EQ(spec.physics_substeps, f.substeps);
    EXPECT_DOUBLE_EQ(spec.control_timestep, f.control_timestep);
    EXPECT_EQ(spec.episode_steps, 1000);
    auto task = make_task(f.name);
    const mjModel* m = task->model();
    EXPECT_EQ(m->nq, f.nq);
    EXPECT_EQ(m->nv, f.nv);
    EXPECT_EQ(m->nu, f.act);
    EXPECT_DOUBLE_EQ(m->opt.timestep, f.timestep);
    EXPECT_EQ(m->opt.integrator, mjINT_EULER);
    EXPECT_EQ(task->observation().size(), f.obs);
    EXPECT_EQ(task->episode_length(), 1000);
    ASSERT_GE(task->camera_id(), 0);
    // Pixels come from camera 0, a tracking view; the quadruped's from camera 2, `y` (DrQ's),
    // which tracks too.
    if (std::string(f.name).rfind("quadruped", 0) == 0) {
      EXPECT_EQ(task->camera_id(), 2);
      EXPECT_STREQ(mj_id2name(m, mjOBJ_CAMERA, 2), "y");
      EXPECT_EQ(m->cam_mode[task->camera_id()], mjCAMLIGHT_TRACKCOM);
    } else {
      EXPECT_EQ(task->camera_id(), 0);
      EXPECT_EQ(m->cam_mode[task->camera_id()], mjCAMLIGHT_TRACKCOM);
    }
    // Small offscreen buffer by default (the renderer sizes its own).
    EXPECT_LE(m->vis.global.offwidth, 128);
    for (int i = 0; i < m->nu; ++i) EXPECT_TRUE(m->actuator_ctrllimited[i]);
  }
}

TEST(Locomotion, EpisodesEndOnlyAtTheTimeLimit) {
  auto task = make_task("hopper_hop");
  std::mt19937_64 rng(5);
  for (int k = 0; k < 999; ++k) {
    const StepResult r = task->step(random_action(rng, 4));
    ASSERT_FALSE(r.terminal || r.truncated || r.unstable) << k;
  }
  const StepResult last = task->step(random_action(rng, 4));
  EXPECT_TRUE(last.truncated);
  EXPECT_FALSE(last.terminal);
}

TEST(Cheetah, ModelFacts) {
  auto task = make_task("cheetah_run");
  const mjModel* m = task->model();
  EXPECT_NEAR(total_mass(m), 14.0, 1e-9);
  struct Joint {
    const char* name;
    double lo, hi, stiffness, damping, gear;
  };
  const Joint joints[] = {{"bthigh", -30, 60, 240, 6, 120}, {"bshin", -50, 50, 180, 4.5, 90},
                          {"bfoot", -230, 50, 120, 3, 60},  {"fthigh", -57, 0.4, 180, 4.5, 90},
                          {"fshin", -70, 50, 120, 3, 60},   {"ffoot", -28, 28, 60, 1.5, 30}};
  for (int i = 0; i < 6; ++i) {
    const Joint& j = joints[i];
    SCOPED_TRACE(j.name);
    const int jid = id(m, mjOBJ_JOINT, j.name);
    EXPECT_TRUE(m->jnt_limited[jid]);
    EXPECT_NEAR(m->jnt_range[2 * jid], j.lo * kDeg, 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * jid + 1], j.hi * kDeg, 1e-9);
    EXPECT_DOUBLE_EQ(m->jnt_stiffness[jid], j.stiffness);
    EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[jid]], j.damping);
    EXPECT_DOUBLE_EQ(m->dof_armature[m->jnt_dofadr[jid]], 0.1);
    EXPECT_EQ(m->actuator_trnid[2 * i], jid);
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], j.gear);
  }
  for (const char* root : {"rootx", "rootz", "rooty"}) {
    const int jid = id(m, mjOBJ_JOINT, root);
    EXPECT_FALSE(m->jnt_limited[jid]);
    EXPECT_EQ(m->dof_damping[m->jnt_dofadr[jid]], 0);
  }
}

TEST(Cheetah, ObservationRewardAndSettledStart) {
  auto task = make_task("cheetah_run");
  const mjModel* m = task->model();
  const mjData* d = task->data();
  for (std::uint64_t seed : {3, 4}) {
    task->reset(seed);
    // 200 settling steps happened before the episode, whose clock starts at 0.
    EXPECT_EQ(d->time, 0);
    EXPECT_GT(d->ncon, 0) << "the cheetah should rest on the ground";
    for (int j = 0; j < m->njnt; ++j) {
      if (m->jnt_limited[j]) {
        EXPECT_GE(d->qpos[m->jnt_qposadr[j]], m->jnt_range[2 * j] - 0.05);
        EXPECT_LE(d->qpos[m->jnt_qposadr[j]], m->jnt_range[2 * j + 1] + 0.05);
      }
    }
    const Eigen::VectorXf& obs = task->observation();
    for (int i = 0; i < 8; ++i) EXPECT_FLOAT_EQ(obs[i], static_cast<float>(d->qpos[i + 1]));
    for (int i = 0; i < 9; ++i) EXPECT_FLOAT_EQ(obs[8 + i], static_cast<float>(d->qvel[i]));
  }
  const int torso = id(m, mjOBJ_BODY, "torso");
  double best = 0;
  check_rewards(
      "cheetah_run", 300,
      [torso](const Task& t, Scratch& s) {
        double v[3];
        s.subtree_linvel(t.data(), torso, v);
        return clip01(v[0] / 10);
      },
      &best);
  EXPECT_GT(best, 0.0) << "a random policy should sometimes move forward";
}

TEST(Walker, ModelFactsAndObservation) {
  auto task = make_task("walker_walk");
  const mjModel* m = task->model();
  const double gears[] = {100, 50, 20, 100, 50, 20};
  const char* joints[] = {"right_hip", "right_knee", "right_ankle",
                          "left_hip",  "left_knee",  "left_ankle"};
  const double ranges[][2] = {{-20, 100}, {-150, 0}, {-45, 45}};
  for (int i = 0; i < 6; ++i) {
    const int jid = id(m, mjOBJ_JOINT, joints[i]);
    EXPECT_EQ(m->actuator_trnid[2 * i], jid);
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], gears[i]);
    EXPECT_NEAR(m->jnt_range[2 * jid], ranges[i % 3][0] * kDeg, 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * jid + 1], ranges[i % 3][1] * kDeg, 1e-9);
    EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[jid]], 0.1);
    EXPECT_DOUBLE_EQ(m->jnt_axis[3 * jid + 1], -1);
  }
  const mjData* d = task->data();
  std::mt19937_64 rng(9);
  for (int k = 0; k < 20; ++k) task->step(random_action(rng, 6));
  const Eigen::VectorXf& obs = task->observation();
  for (int b = 1; b < 8; ++b) {
    EXPECT_FLOAT_EQ(obs[2 * (b - 1)], static_cast<float>(d->xmat[9 * b]));
    EXPECT_FLOAT_EQ(obs[2 * (b - 1) + 1], static_cast<float>(d->xmat[9 * b + 2]));
  }
  EXPECT_FLOAT_EQ(obs[14], static_cast<float>(d->xpos[3 * id(m, mjOBJ_BODY, "torso") + 2]));
  for (int i = 0; i < 9; ++i) EXPECT_FLOAT_EQ(obs[15 + i], static_cast<float>(d->qvel[i]));
}

// stand = (3 standing + upright) / 4 with standing gaussian from 1.2 m (margin 0.6);
// walk and run multiply by (5 clip(v / speed, 0, 1) + 1) / 6.
TEST(Walker, RewardsMatchClosedForm) {
  for (const auto& [name, speed] : std::vector<std::pair<std::string, double>>{
           {"walker_stand", 0}, {"walker_walk", 1}, {"walker_run", 8}}) {
    auto probe = make_task(name);
    const int torso = id(probe->model(), mjOBJ_BODY, "torso");
    double best = 0;
    check_rewards(
        name, 200,
        [torso, speed = speed](const Task& t, Scratch& s) {
          const mjData* d = t.data();
          const double h = d->xpos[3 * torso + 2];
          const double standing = h >= 1.2 ? 1 : gaussian01(1.2 - h, 0.6);
          const double upright = (1 + d->xmat[9 * torso + 8]) / 2;
          const double stand = (3 * standing + upright) / 4;
          if (speed == 0) return stand;
          double v[3];
          s.subtree_linvel(d, torso, v);
          return stand * (5 * clip01(v[0] / speed) + 1) / 6;
        },
        &best);
    EXPECT_GT(best, 0.1) << name;
  }
}

TEST(WalkerHopper, InitRandomisesLimitedAndRotationalJoints) {
  for (const char* name : {"walker_run", "hopper_hop"}) {
    SCOPED_TRACE(name);
    auto task = make_task(name);
    const mjModel* m = task->model();
    const mjData* d = task->data();
    const int rooty = id(m, mjOBJ_JOINT, "rooty");
    const int rootx = id(m, mjOBJ_JOINT, "rootx");
    const int rootz = id(m, mjOBJ_JOINT, "rootz");
    std::vector<double> angles;
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      task->reset(seed);
      for (int j = 0; j < m->njnt; ++j) {
        if (!m->jnt_limited[j]) continue;
        EXPECT_GE(d->qpos[m->jnt_qposadr[j]], m->jnt_range[2 * j]);
        EXPECT_LE(d->qpos[m->jnt_qposadr[j]], m->jnt_range[2 * j + 1]);
      }
      const double a = d->qpos[m->jnt_qposadr[rooty]];
      EXPECT_GE(a, -M_PI);
      EXPECT_LE(a, M_PI);
      angles.push_back(a);
      // Unlimited slides are not moved.
      EXPECT_EQ(d->qpos[m->jnt_qposadr[rootx]], 0);
      EXPECT_EQ(d->qpos[m->jnt_qposadr[rootz]], 0);
    }
    // The unlimited rooty hinge covers the circle, beyond any limited joint's range.
    const auto [lo, hi] = std::minmax_element(angles.begin(), angles.end());
    EXPECT_LT(*lo, -1.5);
    EXPECT_GT(*hi, 1.5);
  }
}

TEST(Hopper, ModelObservationAndRewards) {
  auto task = make_task("hopper_hop");
  const mjModel* m = task->model();
  const double gears[] = {30, 40, 30, 10};
  const char* joints[] = {"waist", "hip", "knee", "ankle"};
  const double ranges[][2] = {{-30, 30}, {-170, 10}, {5, 150}, {-45, 45}};
  for (int i = 0; i < 4; ++i) {
    const int jid = id(m, mjOBJ_JOINT, joints[i]);
    EXPECT_EQ(m->actuator_trnid[2 * i], jid);
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], gears[i]);
    EXPECT_NEAR(m->jnt_range[2 * jid], ranges[i][0] * kDeg, 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * jid + 1], ranges[i][1] * kDeg, 1e-9);
  }
  const int torso = id(m, mjOBJ_BODY, "torso");
  const int foot = id(m, mjOBJ_BODY, "foot");
  const int toe = m->sensor_adr[id(m, mjOBJ_SENSOR, "touch_toe")];
  const int heel = m->sensor_adr[id(m, mjOBJ_SENSOR, "touch_heel")];
  std::mt19937_64 rng(2);
  bool touched = false;
  for (int k = 0; k < 600; ++k) {
    if (k % 150 == 0) task->reset(k / 150);
    task->step(random_action(rng, 4));
    const Eigen::VectorXf& obs = task->observation();
    const mjData* d = task->data();
    for (int i = 0; i < 6; ++i) ASSERT_FLOAT_EQ(obs[i], static_cast<float>(d->qpos[i + 1]));
    for (int i = 0; i < 7; ++i) ASSERT_FLOAT_EQ(obs[6 + i], static_cast<float>(d->qvel[i]));
    ASSERT_FLOAT_EQ(obs[13], static_cast<float>(std::log1p(d->sensordata[toe])));
    ASSERT_FLOAT_EQ(obs[14], static_cast<float>(std::log1p(d->sensordata[heel])));
    touched = touched || obs[13] > 0 || obs[14] > 0;
  }
  EXPECT_TRUE(touched) << "the foot should touch the floor in one of 4 episodes";

  auto standing = [torso, foot](const mjData* d) {
    const double h = d->xipos[3 * torso + 2] - d->xipos[3 * foot + 2];
    return (h >= 0.6 && h <= 2) ? 1.0 : 0.0;
  };
  check_rewards("hopper_hop", 200, [&](const Task& t, Scratch& s) {
    double v[3];
    s.subtree_linvel(t.data(), torso, v);
    return standing(t.data()) * clip01(v[0] / 2);
  });
  check_rewards("hopper_stand", 200, [&](const Task& t, Scratch&) {
    double c = 0;
    for (int i = 0; i < 4; ++i) c += 1 - t.data()->ctrl[i] * t.data()->ctrl[i];
    return standing(t.data()) * (4 + c / 4) / 5;
  });

  // Upright at rest (qpos0) counts as standing: zero action gives the full stand reward.
  auto stand = make_task("hopper_stand");
  mjData* d = stand->data();
  mj_resetData(stand->model(), d);
  mj_forward(stand->model(), d);
  EXPECT_EQ(standing(d), 1.0);
}

TEST(Humanoid, ModelFacts) {
  auto task = make_task("humanoid_run");
  const mjModel* m = task->model();
  EXPECT_NEAR(total_mass(m), 40.84, 0.01);
  EXPECT_EQ(m->jnt_type[0], mjJNT_FREE);
  struct Joint {
    const char* name;
    double lo, hi, gear;
  };
  const Joint joints[] = {{"abdomen_z", -45, 45, 40},       {"abdomen_y", -75, 30, 40},
                          {"abdomen_x", -35, 35, 40},       {"right_hip_x", -25, 5, 40},
                          {"right_hip_z", -60, 35, 40},     {"right_hip_y", -110, 20, 120},
                          {"left_hip_y", -120, 20, 120},    {"right_knee", -160, 2, 80},
                          {"left_knee", -160, 2, 80},       {"right_ankle_y", -50, 50, 20},
                          {"left_ankle_x", -50, 50, 20},    {"right_shoulder1", -85, 60, 20},
                          {"right_shoulder2", -85, 60, 20}, {"left_shoulder1", -60, 85, 20},
                          {"left_shoulder2", -60, 85, 20},  {"right_elbow", -90, 50, 40},
                          {"left_elbow", -90, 50, 40}};
  for (const Joint& j : joints) {
    SCOPED_TRACE(j.name);
    const int jid = id(m, mjOBJ_JOINT, j.name);
    EXPECT_NEAR(m->jnt_range[2 * jid], j.lo * kDeg, 1e-9);
    EXPECT_NEAR(m->jnt_range[2 * jid + 1], j.hi * kDeg, 1e-9);
    const int aid = id(m, mjOBJ_ACTUATOR, j.name);
    EXPECT_EQ(m->actuator_trnid[2 * aid], jid);
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * aid], j.gear);
  }
  // Joint classes: big_stiff_joint, big_joint, default, and the ankles' own stiffness.
  auto stiffness = [&](const char* n) { return m->jnt_stiffness[id(m, mjOBJ_JOINT, n)]; };
  auto damping = [&](const char* n) {
    return m->dof_damping[m->jnt_dofadr[id(m, mjOBJ_JOINT, n)]];
  };
  EXPECT_EQ(stiffness("abdomen_z"), 20);
  EXPECT_EQ(damping("abdomen_z"), 5);
  EXPECT_EQ(stiffness("abdomen_y"), 10);
  EXPECT_EQ(stiffness("right_knee"), 1);
  EXPECT_EQ(damping("right_knee"), 0.2);
  EXPECT_EQ(stiffness("right_ankle_y"), 6);
  EXPECT_EQ(stiffness("right_ankle_x"), 3);
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] == 0) continue;
    EXPECT_EQ(m->geom_condim[g], 1);
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g], 0.7);
  }
}

TEST(Humanoid, InitHasNoContactsAndObservationLayout) {
  auto task = make_task("humanoid_walk");
  const mjModel* m = task->model();
  const mjData* d = task->data();
  const int torso = id(m, mjOBJ_BODY, "torso");
  const int head = id(m, mjOBJ_BODY, "head");
  const int limbs[] = {id(m, mjOBJ_BODY, "left_hand"), id(m, mjOBJ_BODY, "left_foot"),
                       id(m, mjOBJ_BODY, "right_hand"), id(m, mjOBJ_BODY, "right_foot")};
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    task->reset(seed);
    EXPECT_EQ(d->ncon, 0) << seed;
    // Free joint: position kept, orientation normalize(rand(4)) with all components >= 0.
    EXPECT_DOUBLE_EQ(d->qpos[2], 1.5);
    for (int c = 3; c < 7; ++c) EXPECT_GE(d->qpos[c], 0);
    const Eigen::VectorXf& o = task->observation();
    for (int i = 0; i < 21; ++i) EXPECT_FLOAT_EQ(o[i], static_cast<float>(d->qpos[7 + i]));
    EXPECT_FLOAT_EQ(o[21], static_cast<float>(d->xpos[3 * head + 2]));
    for (int e = 0; e < 4; ++e) {
      double rel[3], local[3];
      mju_sub3(rel, d->xpos + 3 * limbs[e], d->xpos + 3 * torso);
      mju_mulMatTVec(local, d->xmat + 9 * torso, rel, 3, 3);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(o[22 + 3 * e + c], local[c], 1e-6);
    }
    for (int c = 0; c < 3; ++c)
      EXPECT_FLOAT_EQ(o[34 + c], static_cast<float>(d->xmat[9 * torso + 6 + c]));
    for (int i = 0; i < 27; ++i) EXPECT_FLOAT_EQ(o[40 + i], static_cast<float>(d->qvel[i]));
  }
}

TEST(Humanoid, RewardsMatchClosedForm) {
  for (const auto& [name, speed] : std::vector<std::pair<std::string, double>>{
           {"humanoid_stand", 0}, {"humanoid_walk", 1}, {"humanoid_run", 10}}) {
    auto probe = make_task(name);
    const mjModel* m = probe->model();
    const int torso = id(m, mjOBJ_BODY, "torso");
    const int head = id(m, mjOBJ_BODY, "head");
    check_rewards(name, 150, [=, speed = speed](const Task& t, Scratch& s) {
      const mjData* d = t.data();
      const double h = d->xpos[3 * head + 2];
      const double standing = h >= 1.4 ? 1 : gaussian01(1.4 - h, 0.35);
      const double zz = d->xmat[9 * torso + 8];
      const double upright = zz >= 0.9 ? 1 : clip01(1 - (0.9 - zz) / 1.9);
      double c = 0;
      for (int i = 0; i < 21; ++i) c += 1 - d->ctrl[i] * d->ctrl[i];
      const double small_control = (4 + c / 21) / 5;
      double v[3];
      s.subtree_linvel(d, torso, v);
      const double move = speed == 0 ? (gaussian01(v[0], 2) + gaussian01(v[1], 2)) / 2
                                     : (5 * clip01(std::hypot(v[0], v[1]) / speed) + 1) / 6;
      return small_control * standing * upright * move;
    });
  }
}

TEST(Quadruped, ModelFacts) {
  auto task = make_task("quadruped_walk");
  const mjModel* m = task->model();
  EXPECT_EQ(m->na, 12);
  EXPECT_EQ(m->neq, 4);
  EXPECT_EQ(m->ntendon, 12);
  const char* legs[] = {"front_left", "front_right", "back_right", "back_left"};
  for (int l = 0; l < 4; ++l) {
    SCOPED_TRACE(legs[l]);
    const std::string leg = legs[l];
    for (const auto& [kind, lo, hi] : std::vector<std::tuple<std::string, double, double>>{
             {"yaw", -1, 1}, {"lift", -1, 1.1}, {"extend", -0.8, 0.8}}) {
      const int a = id(m, mjOBJ_ACTUATOR, (kind + "_" + leg).c_str());
      EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * a], lo);
      EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * a + 1], hi);
      // Position servo: gain 1000 on the activation, bias -1000 x length, filter tau 0.1 s.
      EXPECT_EQ(m->actuator_dyntype[a], mjDYN_FILTER);
      EXPECT_DOUBLE_EQ(m->actuator_dynprm[mjNDYN * a], 0.1);
      EXPECT_DOUBLE_EQ(m->actuator_gainprm[mjNGAIN * a], 1000);
      EXPECT_EQ(m->actuator_biastype[a], mjBIAS_AFFINE);
      EXPECT_DOUBLE_EQ(m->actuator_biasprm[mjNBIAS * a + 1], -1000);
      EXPECT_EQ(m->actuator_trntype[a], kind == "yaw" ? mjTRN_JOINT : mjTRN_TENDON);
    }
    struct Range {
      const char* kind;
      double lo, hi;
    };
    for (const Range& r : {Range{"yaw", -50, 50}, Range{"pitch", -20, 60}, Range{"knee", -60, 50},
                           Range{"ankle", -45, 55}}) {
      const int j = id(m, mjOBJ_JOINT, (std::string(r.kind) + "_" + leg).c_str());
      EXPECT_NEAR(m->jnt_range[2 * j], r.lo * kDeg, 1e-9);
      EXPECT_NEAR(m->jnt_range[2 * j + 1], r.hi * kDeg, 1e-9);
      EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[j]], 30);
    }
  }
  // Floor half-size follows the task: 10 m (walk), 100 m (run).
  EXPECT_DOUBLE_EQ(m->geom_size[3 * id(m, mjOBJ_GEOM, "floor")], 10);
  auto run = make_task("quadruped_run");
  EXPECT_DOUBLE_EQ(run->model()->geom_size[3 * id(run->model(), mjOBJ_GEOM, "floor")], 100);
}

TEST(Quadruped, ActionMapsOntoAsymmetricCtrlrange) {
  auto task = make_task("quadruped_run");
  const mjModel* m = task->model();
  const int lift = id(m, mjOBJ_ACTUATOR, "lift_back_left");
  const int extend = id(m, mjOBJ_ACTUATOR, "extend_front_right");
  for (const auto& [a, lift_ctrl, extend_ctrl] :
       std::vector<std::tuple<float, double, double>>{{-1.0f, -1.0, -0.8},
                                                      {1.0f, 1.1, 0.8},
                                                      {0.0f, 0.05, 0.0},
                                                      {0.5f, 0.575, 0.4},
                                                      {7.0f, 1.1, 0.8}}) {
    task->reset(0);
    task->step(Eigen::VectorXf::Constant(12, a));
    EXPECT_NEAR(task->data()->ctrl[lift], lift_ctrl, 1e-7) << a;
    EXPECT_NEAR(task->data()->ctrl[extend], extend_ctrl, 1e-7) << a;
  }
}

TEST(Quadruped, InitObservationAndCoupling) {
  auto task = make_task("quadruped_walk");
  const mjModel* m = task->model();
  mjData* d = task->data();
  const int torso = id(m, mjOBJ_BODY, "torso");
  int upside_down = 0;
  for (std::uint64_t seed = 0; seed < 12; ++seed) {
    task->reset(seed);
    EXPECT_EQ(d->ncon, 0) << seed;
    for (int i = 7; i < m->nq; ++i) EXPECT_EQ(d->qpos[i], 0);
    EXPECT_EQ(d->qpos[0], 0);
    EXPECT_EQ(d->qpos[1], 0);
    if (d->xmat[9 * torso + 8] < 0) ++upside_down;
    // The lowest contact-free height on a 1 cm grid: 1 cm lower touches the floor.
    Scratch s(m);
    mj_copyData(s.data, m, d);
    s.data->qpos[2] -= 0.01;
    mj_forward(m, s.data);
    EXPECT_GT(s.data->ncon, 0) << seed;
  }
  EXPECT_GT(upside_down, 0) << "orientations should cover the sphere";

  std::mt19937_64 rng(4);
  const int velocimeter = m->sensor_adr[id(m, mjOBJ_SENSOR, "velocimeter")];
  const int accel = m->sensor_adr[id(m, mjOBJ_SENSOR, "imu_accel")];
  const int gyro = m->sensor_adr[id(m, mjOBJ_SENSOR, "imu_gyro")];
  const int force = m->sensor_adr[id(m, mjOBJ_SENSOR, "force_toe_front_left")];
  const int torque = m->sensor_adr[id(m, mjOBJ_SENSOR, "torque_toe_back_left")];
  for (int k = 0; k < 100; ++k) task->step(random_action(rng, 12));
  const Eigen::VectorXf& o = task->observation();
  for (int i = 0; i < 16; ++i) EXPECT_FLOAT_EQ(o[i], static_cast<float>(d->qpos[7 + i]));
  for (int i = 0; i < 16; ++i) EXPECT_FLOAT_EQ(o[16 + i], static_cast<float>(d->qvel[6 + i]));
  for (int i = 0; i < 12; ++i) EXPECT_FLOAT_EQ(o[32 + i], static_cast<float>(d->act[i]));
  for (int c = 0; c < 3; ++c) {
    EXPECT_FLOAT_EQ(o[44 + c], static_cast<float>(d->sensordata[velocimeter + c]));
    EXPECT_FLOAT_EQ(o[48 + c], static_cast<float>(d->sensordata[accel + c]));
    EXPECT_FLOAT_EQ(o[51 + c], static_cast<float>(d->sensordata[gyro + c]));
    EXPECT_FLOAT_EQ(o[54 + c], static_cast<float>(std::asinh(d->sensordata[force + c])));
    EXPECT_FLOAT_EQ(o[75 + c], static_cast<float>(std::asinh(d->sensordata[torque + c])));
  }
  EXPECT_FLOAT_EQ(o[47], static_cast<float>(d->xmat[9 * torso + 8]));
  // The activations moved off zero, and the equality keeps each coupling tendon near 0.
  EXPECT_GT(o.segment(32, 12).cwiseAbs().maxCoeff(), 0.05);
  for (int t = 0; t < m->ntendon; ++t) {
    if (std::string(mj_id2name(m, mjOBJ_TENDON, t)).rfind("coupling", 0) == 0) {
      EXPECT_LT(std::fabs(d->ten_length[t]), 0.05) << mj_id2name(m, mjOBJ_TENDON, t);
    }
  }
}

TEST(Quadruped, ActivationFollowsFirstOrderFilter) {
  auto task = make_task("quadruped_walk");
  task->reset(3);
  const mjModel* m = task->model();
  const int lift = id(m, mjOBJ_ACTUATOR, "lift_front_left");
  task->step(Eigen::VectorXf::Constant(12, 1.0f));
  // Four Euler steps of act' = (ctrl - act) / 0.1 from 0, dt = 5 ms.
  EXPECT_NEAR(task->data()->act[lift], 1.1 * (1 - std::pow(1 - 0.005 / 0.1, 4)), 1e-9);
}

// upright = (1 + zz) / 2; move: run clip((v + 5) / 10, 0, 1), walk clip(v + 0.5, 0, 1), with v the
// forward velocity in the torso frame (recomputed here with mj_objectVelocity on the imu site).
TEST(Quadruped, RewardsMatchClosedForm) {
  for (const auto& [name, run] : std::vector<std::pair<std::string, bool>>{
           {"quadruped_walk", false}, {"quadruped_run", true}}) {
    auto probe = make_task(name);
    const int torso = id(probe->model(), mjOBJ_BODY, "torso");
    const int imu = id(probe->model(), mjOBJ_SITE, "imu");
    double best = 0;
    check_rewards(
        name, 200,
        [=, run = run](const Task& t, Scratch& s) {
          mj_copyData(s.data, s.model, t.data());
          double vel[6];
          mj_objectVelocity(s.model, s.data, mjOBJ_SITE, imu, vel, 1);
          const double upright = (1 + s.data->xmat[9 * torso + 8]) / 2;
          return upright * (run ? clip01((vel[3] + 5) / 10) : clip01(vel[3] + 0.5));
        },
        &best);
    EXPECT_GT(best, 0.2) << name;
  }
}

TEST(Locomotion, SameSeedSameEpisodeDifferentSeedDifferent) {
  for (const Facts& f : kFacts) {
    SCOPED_TRACE(f.name);
    auto a = make_task(f.name);
    auto b = make_task(f.name);
    std::mt19937_64 rng(11);
    std::vector<Eigen::VectorXf> actions;
    for (int k = 0; k < 50; ++k) actions.push_back(random_action(rng, f.act));
    a->reset(42);
    b->reset(7);
    b->reset(42);  // reseeding wipes the history
    EXPECT_FALSE((a->observation().array() != b->observation().array()).any());
    for (const auto& act : actions) {
      const StepResult ra = a->step(act);
      const StepResult rb = b->step(act);
      ASSERT_EQ(ra.reward, rb.reward);
      ASSERT_FALSE((a->observation().array() != b->observation().array()).any());
    }
    b->reset(43);
    a->reset(42);
    EXPECT_TRUE((a->observation().array() != b->observation().array()).any());
  }
}

// dm_control steps with mj_step2 then mj_step1, so observations and rewards see kinematics
// (xpos, xmat, position/velocity sensors) of the state just reached. A plain mj_step leaves them
// one physics step behind qpos/qvel.
TEST(Locomotion, ObservationAndRewardSeeTheNewState) {
  for (const char* name : {"cheetah_run", "walker_walk", "quadruped_walk"}) {
    SCOPED_TRACE(name);
    auto task = make_task(name);
    Scratch s(task->model());
    std::mt19937_64 rng(8);
    for (int k = 0; k < 30; ++k) task->step(random_action(rng, task->action_dim()));
    mj_copyData(s.data, s.model, task->data());
    mj_forward(s.model, s.data);
    const int torso = id(s.model, mjOBJ_BODY, "torso");
    const int vel = s.model->sensor_adr[0];  // first sensor: a velocity sensor in each model
    double xmat_error = 0, sensor_error = 0;
    for (int c = 0; c < 9; ++c) {
      xmat_error = std::max(
          xmat_error, std::fabs(task->data()->xmat[9 * torso + c] - s.data->xmat[9 * torso + c]));
    }
    for (int c = 0; c < 3; ++c) {
      sensor_error = std::max(
          sensor_error, std::fabs(task->data()->sensordata[vel + c] - s.data->sensordata[vel + c]));
    }
    EXPECT_LT(xmat_error, 1e-12) << "torso xmat lags qpos";
    EXPECT_LT(sensor_error, 1e-12) << "velocity sensor lags qvel";
  }
}

}  // namespace
}  // namespace ntk_sac::tasks
