// The tasks as an agent of DeepMind Control experiences them: initial-state distributions,
// reachable states, contacts and touch, and where things are in the rendered frame. Expected
// values come from dm_control's suite (its XMLs at qpos0 and its task code), not from our models:
// a model with the right masses but DMC's geometry or cameras wrong fails here.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "ntk_sac/tasks/image.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::tasks {
namespace {

int id(const mjModel* m, mjtObj type, const char* name) {
  const int i = mj_name2id(m, type, name);
  EXPECT_GE(i, 0) << name;
  return std::max(i, 0);
}

Eigen::VectorXf random_action(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<float> u(-1, 1);
  Eigen::VectorXf a(n);
  for (int i = 0; i < n; ++i) a[i] = u(rng);
  return a;
}

// A fixed camera as DMC places it: position, the x and y axes of its frame (MuJoCo's xyaxes) and
// the vertical field of view (MuJoCo's default 45 deg).
struct Camera {
  Eigen::Vector3d pos, x, y;
  double fovy_deg = 45;
};

// Pixel (column, row; rows top-down) where a world point appears in a width x height frame.
Eigen::Vector2d project(const Camera& cam, const Eigen::Vector3d& point, int width, int height) {
  const Eigen::Vector3d x = cam.x.normalized();
  const Eigen::Vector3d y = (cam.y - cam.y.dot(x) * x).normalized();
  const Eigen::Vector3d back = x.cross(y);  // MuJoCo cameras look along -z
  const Eigen::Vector3d d = point - cam.pos;
  const double depth = -d.dot(back);
  const double t = std::tan(cam.fovy_deg * M_PI / 360);
  const double ndc_x = d.dot(x) / (depth * t * width / height);
  const double ndc_y = d.dot(y) / (depth * t);
  return {(ndc_x + 1) / 2 * width, (1 - ndc_y) / 2 * height};
}

// Paints geoms (or a site) pure green so that the test can find them in a frame.
void paint_geom_green(mjModel* m, int geom) {
  m->geom_matid[geom] = -1;
  m->geom_rgba[4 * geom + 0] = 0;
  m->geom_rgba[4 * geom + 1] = 1;
  m->geom_rgba[4 * geom + 2] = 0;
  m->geom_rgba[4 * geom + 3] = 1;
}
void paint_site_green(mjModel* m, int site) {
  m->site_matid[site] = -1;
  m->site_rgba[4 * site + 0] = 0;
  m->site_rgba[4 * site + 1] = 1;
  m->site_rgba[4 * site + 2] = 0;
  m->site_rgba[4 * site + 3] = 1;
}

struct Blob {
  int count = 0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // column, row (pixel centres at +0.5)
};
Blob green_pixels(const Image& image) {
  Blob blob;
  for (int row = 0; row < image.height; ++row) {
    for (int col = 0; col < image.width; ++col) {
      const std::uint8_t* p = &image.rgb[3 * (row * image.width + col)];
      if (p[1] > 120 && p[0] + 60 < p[1] && p[2] + 60 < p[1]) {
        ++blob.count;
        blob.centroid += Eigen::Vector2d(col + 0.5, row + 0.5);
      }
    }
  }
  if (blob.count > 0) blob.centroid /= blob.count;
  return blob;
}

Eigen::Vector3d geom_pos(const Task& task, int geom) {
  return Eigen::Map<const Eigen::Vector3d>(task.data()->geom_xpos + 3 * geom);
}

// The centroid of the geoms, painted green, in the task's pixel frame is where DMC's camera sees
// `point` (their common centre).
void expect_seen_where_dmc_camera_sees(Task& task, const std::vector<int>& geoms,
                                       const Eigen::Vector3d& point, const Camera& cam, int size,
                                       double tolerance_px) {
  for (int g : geoms) paint_geom_green(const_cast<mjModel*>(task.model()), g);
  const std::string name = mj_id2name(task.model(), mjOBJ_GEOM, geoms[0]);
  const Blob blob = green_pixels(task.render(size, size));
  ASSERT_GT(blob.count, 3) << name << " not visible";
  const Eigen::Vector2d expected = project(cam, point, size, size);
  EXPECT_NEAR(blob.centroid.x(), expected.x(), tolerance_px) << name;
  EXPECT_NEAR(blob.centroid.y(), expected.y(), tolerance_px) << name;
}
void expect_seen_where_dmc_camera_sees_it(Task& task, int geom, const Camera& cam, int size,
                                          double tolerance_px) {
  expect_seen_where_dmc_camera_sees(task, {geom}, geom_pos(task, geom), cam, size, tolerance_px);
}

// ---------------------------------------------------------------------------------------------
// ball_in_cup

// DMC's cup bottom at qpos0: the bottom capsule's axis at world z 0.5 (cup body at 0.6, bottom
// 0.1 below it).
constexpr double kCupBottomZ = 0.5;

TEST(BallInCupFidelity, InitialStatesAsInDmc) {
  auto task = make_task("ball_in_cup_catch");
  const mjModel* m = task->model();
  const mjData* d = task->data();
  const int ball = id(m, mjOBJ_BODY, "ball");
  const int target = id(m, mjOBJ_SITE, "target");
  const int n = 4000;
  int above_bottom = 0, in_target = 0;
  double min_z = 1e9, max_z = -1e9;
  for (int seed = 0; seed < n; ++seed) {
    task->reset(seed);
    ASSERT_EQ(d->ncon, 0);
    const double z = d->xpos[3 * ball + 2];
    min_z = std::min(min_z, z);
    max_z = std::max(max_z, z);
    if (z > kCupBottomZ) ++above_bottom;
    // DMC's in-target test: ball centre within the target box shrunk by the ball radius.
    const double dx = d->xpos[3 * ball] - d->site_xpos[3 * target];
    const double dz = z - d->site_xpos[3 * target + 2];
    if (std::fabs(dx) < 0.05 - 0.025 && std::fabs(dz) < 0.05 - 0.025) ++in_target;
    // Observation entry 3 is the ball's slide joint: world z minus the ball body's 0.2.
    ASSERT_NEAR(task->observation()[3], z - 0.2, 1e-6);
    ASSERT_NEAR(task->observation()[2], d->xpos[3 * ball], 1e-6);
  }
  // ball_z ~ U(0.2, 0.5) on a body at z 0.2: world z 0.4-0.7.
  EXPECT_GT(min_z, 0.4 - 1e-9);
  EXPECT_LT(max_z, 0.7 + 1e-9);
  EXPECT_LT(min_z, 0.41);
  EXPECT_GT(max_z, 0.69);
  // About two thirds above the cup bottom (penetrating starts are redrawn), ~1.5% in the target.
  RecordProperty("starts_above_cup_bottom", std::to_string(double(above_bottom) / n));
  RecordProperty("starts_in_target", std::to_string(double(in_target) / n));
  EXPECT_NEAR(double(above_bottom) / n, 0.65, 0.04) << above_bottom;
  EXPECT_GT(double(in_target) / n, 0.008) << in_target;
  EXPECT_LT(double(in_target) / n, 0.025) << in_target;
}

TEST(BallInCupFidelity, CupHasAnOpenTopAndHoldsTheBall) {
  auto task = make_task("ball_in_cup_catch");
  const mjModel* m = task->model();
  mjData* d = task->data();
  const int ball_x = m->jnt_qposadr[id(m, mjOBJ_JOINT, "ball_x")];
  const int ball_z = m->jnt_qposadr[id(m, mjOBJ_JOINT, "ball_z")];
  // Cup body mass of DMC's five capsules (density 1000).
  EXPECT_NEAR(m->body_mass[id(m, mjOBJ_BODY, "cup")], 0.0652, 0.0005);
  // A ball released at rest 5 cm above the cup's rim (world z 0.65) falls in, straight down
  // (no lips, no lid), and stays caught: reward 1 for the rest of the second.
  task->reset(0);
  mju_zero(d->qpos, m->nq);
  mju_zero(d->qvel, m->nv);
  d->qpos[ball_x] = 0;
  d->qpos[ball_z] = 0.65 - 0.2;
  mj_forward(m, d);
  double reward_last_half = 0;
  for (int k = 0; k < 50; ++k) {
    const double r = task->step(Eigen::VectorXf::Zero(2)).reward;
    if (k >= 25) reward_last_half += r;
  }
  EXPECT_EQ(reward_last_half, 25);
  // It rests on the bottom (the cup sags on its spring): 0.008 capsule radius plus 0.025 ball
  // radius above the bottom 0.1 below the cup's origin.
  const double ball_in_cup_z =
      d->xpos[3 * id(m, mjOBJ_BODY, "ball") + 2] - d->xpos[3 * id(m, mjOBJ_BODY, "cup") + 2];
  EXPECT_NEAR(ball_in_cup_z, -0.1 + 0.033, 0.005);
  // The interior is 0.084 m wide: a ball 3 cm off-centre touches a wall, one 1.5 cm off fits.
  for (const auto& [x, touches] : {std::pair{0.015, false}, std::pair{0.03, true}}) {
    mju_zero(d->qpos, m->nq);
    d->qpos[ball_x] = x;
    d->qpos[ball_z] = 0.56 - 0.2;
    mj_forward(m, d);
    EXPECT_EQ(d->ncon > 0, touches) << x;
  }
}

// DMC's pixels come from camera 0, 1 m in front at z 0.8, looking 26.6 deg down: the cup's
// bottom appears above the frame's centre, the ball hanging below it lower.
TEST(BallInCupFidelity, CameraZeroSeesTheCupFromAbove) {
  const Camera cam0{{0, -1, 0.8}, {1, 0, 0}, {0, 1, 2}};
  auto task = make_task("ball_in_cup_catch");
  const mjModel* m = task->model();
  const int bottom = id(m, mjOBJ_GEOM, "cup_part_2");
  expect_seen_where_dmc_camera_sees_it(*task, bottom, cam0, 84, 1.5);
  const Eigen::Vector2d cup_px = project(cam0, geom_pos(*task, bottom), 84, 84);
  EXPECT_LT(cup_px.y(), 42 - 10);  // the cup is in the upper part of the frame
  // The ball hanging 15 cm below and 10 cm right of the cup's origin.
  auto hanging = make_task("ball_in_cup_catch");
  mjData* d = hanging->data();
  d->qpos[m->jnt_qposadr[id(m, mjOBJ_JOINT, "ball_x")]] = 0.1;
  d->qpos[m->jnt_qposadr[id(m, mjOBJ_JOINT, "ball_z")]] = 0.45 - 0.2;
  mj_forward(hanging->model(), d);
  expect_seen_where_dmc_camera_sees_it(*hanging, id(m, mjOBJ_GEOM, "ball"), cam0, 84, 1.5);
  // The target box is not drawn (group 4), whatever its colour.
  auto fresh = make_task("ball_in_cup_catch");
  paint_site_green(const_cast<mjModel*>(fresh->model()), id(m, mjOBJ_SITE, "target"));
  EXPECT_EQ(green_pixels(fresh->render(84, 84)).count, 0);
}

// ---------------------------------------------------------------------------------------------
// cartpole

// DMC's rails are soft (limit solref 0.08, 1): pushed with full force, the cart runs ~16 cm past
// the nominal 1.8 m before the limit holds it.
TEST(CartpoleFidelity, FullPushTakesTheCartPastTheRail) {
  for (const float push : {1.0f, -1.0f}) {
    auto task = make_task("cartpole_balance");
    task->reset(0);
    double furthest = 0;
    for (int k = 0; k < 400; ++k) {
      task->step(Eigen::VectorXf::Constant(1, push));
      furthest = std::max(furthest, push * task->data()->qpos[0]);
    }
    RecordProperty(push > 0 ? "furthest_right" : "furthest_left", std::to_string(furthest));
    EXPECT_GT(furthest, 1.9) << push;
    EXPECT_LT(furthest, 2.05) << push;
  }
}

// Camera 0 ("fixed") at (0, -4, 1), level: the cart (z 1) is on the frame's middle row.
TEST(CartpoleFidelity, FixedCameraLayout) {
  auto task = make_task("cartpole_swingup");
  task->reset(0);
  const Camera fixed{{0, -4, 1}, {1, 0, 0}, {0, 0, 1}};
  expect_seen_where_dmc_camera_sees_it(*task, id(task->model(), mjOBJ_GEOM, "cart"), fixed, 84,
                                       1.5);
}

// ---------------------------------------------------------------------------------------------
// finger

TEST(FingerFidelity, OnlyTheFingertipTouchesAndTheTouchSensorsSeeIt) {
  auto task = make_task("finger_turn_hard");
  const mjModel* m = task->model();
  const mjData* d = task->data();
  // DMC's body masses: the decorations on the hinges carry mass.
  EXPECT_NEAR(m->body_mass[id(m, mjOBJ_BODY, "proximal")], 0.833, 0.002);
  EXPECT_NEAR(m->body_mass[id(m, mjOBJ_BODY, "spinner")], 2.459, 0.002);
  const int distal_body = id(m, mjOBJ_BODY, "distal");
  const int fingertip = id(m, mjOBJ_GEOM, "fingertip");
  std::mt19937_64 rng(5);
  int finger_contact_steps = 0, touched_steps = 0, other_finger_contacts = 0;
  for (int episode = 0; episode < 10; ++episode) {
    task->reset(episode);
    EXPECT_EQ(d->ncon, 0);
    for (int k = 0; k < 500; ++k) {
      task->step(random_action(rng, 2));
      bool finger_contact = false;
      for (int c = 0; c < d->ncon; ++c) {
        for (int g : {d->contact[c].geom1, d->contact[c].geom2}) {
          const int b = m->geom_bodyid[g];
          if (b == distal_body) {
            other_finger_contacts += g != fingertip;
            finger_contact = true;
          }
        }
      }
      const bool touched = task->observation()[7] > 0 || task->observation()[8] > 0;
      finger_contact_steps += finger_contact;
      touched_steps += touched;
    }
  }
  // Random flailing reaches the spinner now and then, and the touch sites (around the
  // fingertip's end) register many of those contacts.
  RecordProperty("fingertip_contact_steps", finger_contact_steps);
  RecordProperty("touch_steps", touched_steps);
  EXPECT_EQ(other_finger_contacts, 0) << "the distal capsule collides";
  EXPECT_GT(finger_contact_steps, 20);
  EXPECT_GT(touched_steps, finger_contact_steps / 2) << finger_contact_steps << " contact steps";
}

// Camera 0 as ball_in_cup's: the spinner's capsules, around its hinge 0.2 m right of centre.
TEST(FingerFidelity, CameraZeroLooksDown) {
  auto task = make_task("finger_spin");
  task->reset(0);
  const Camera cam0{{0, -1, 0.8}, {1, 0, 0}, {0, 1, 2}};
  const mjModel* m = task->model();
  const int spinner = id(m, mjOBJ_BODY, "spinner");
  const Eigen::Vector3d hinge(task->data()->xpos + 3 * spinner);
  expect_seen_where_dmc_camera_sees(*task, {id(m, mjOBJ_GEOM, "cap1"), id(m, mjOBJ_GEOM, "cap2")},
                                    hinge, cam0, 84, 2.5);
}

// ---------------------------------------------------------------------------------------------
// quadruped

// Pixels from DMC's camera 2, `y` (DrQ's choice), which tracks the body from the side: the torso
// is in the middle of the frame.
TEST(QuadrupedFidelity, PixelsFromCameraTwoSeeTheTorso) {
  auto task = make_task("quadruped_walk");
  const mjModel* m = task->model();
  EXPECT_EQ(task->camera_id(), 2);
  EXPECT_EQ(m->ncam, 4);
  task->reset(3);
  paint_geom_green(const_cast<mjModel*>(m), id(m, mjOBJ_GEOM, "torso"));
  const Blob blob = green_pixels(task->render(84, 84));
  EXPECT_GT(blob.count, 40);
  EXPECT_NEAR(blob.centroid.x(), 42, 12);
  EXPECT_NEAR(blob.centroid.y(), 42, 20);
}

// DMC's contacts (solref 0.01 1, solimp 0.9 0.99 0.003): standing still, the toes sink less than
// 3 mm into the floor (MuJoCo's default softness lets them sink ~7 mm).
TEST(QuadrupedFidelity, StandsOnSoftContacts) {
  auto task = make_task("quadruped_walk");
  mjData* d = task->data();
  task->reset(0);
  // Upright, dropped from its contact-free height.
  d->qpos[3] = 1;
  d->qpos[4] = d->qpos[5] = d->qpos[6] = 0;
  for (int k = 0; k < 300; ++k) task->step(Eigen::VectorXf::Zero(12));
  double deepest = 0;
  for (int c = 0; c < d->ncon; ++c) deepest = std::min(deepest, d->contact[c].dist);
  EXPECT_GT(d->ncon, 3);
  EXPECT_LT(deepest, -0.0005);
  RecordProperty("toe_depth", std::to_string(-deepest));
  EXPECT_GT(deepest, -0.003) << "toes sink " << -deepest << " m";
}

// ---------------------------------------------------------------------------------------------
// humanoid

// DMC tilts the lower waist and the pelvis by quat (1, 0, -0.002, 0) each: at qpos0 the pelvis
// is pitched by 2 x 2 asin(0.002) about -y, and the feet sit ~7 mm further forward than without.
TEST(HumanoidFidelity, PelvisPitchAtQpos0) {
  auto task = make_task("humanoid_run");
  mjModel* m = const_cast<mjModel*>(task->model());
  mjData* d = mj_makeData(m);
  mj_forward(m, d);
  const int pelvis = id(m, mjOBJ_BODY, "pelvis");
  const int foot = id(m, mjOBJ_BODY, "right_foot");
  // xz element of the pelvis' world rotation: sin of its pitch about y.
  const double pitch = std::asin(d->xmat[9 * pelvis + 2]);
  EXPECT_NEAR(pitch, -4 * std::asin(0.002 / std::sqrt(1 + 0.002 * 0.002)), 1e-6);
  const double foot_x = d->xpos[3 * foot];
  for (const char* b : {"lower_waist", "pelvis"}) {
    mjtNum* q = m->body_quat + 4 * id(m, mjOBJ_BODY, b);
    q[0] = 1;
    q[1] = q[2] = q[3] = 0;
  }
  mj_forward(m, d);
  EXPECT_NEAR(std::fabs(foot_x - d->xpos[3 * foot]), 0.007, 0.002);
  mj_deleteData(d);
}

// ---------------------------------------------------------------------------------------------
// pendulum, acrobot, reacher

// Pendulum camera 0 at (0, -1.5, 2), 45 deg down: the mass appears where that camera sees it,
// upright and hanging.
TEST(SmallTasksFidelity, PendulumCameraLooksDown) {
  for (const double angle : {0.0, M_PI}) {
    auto task = make_task("pendulum_swingup");
    task->data()->qpos[0] = angle;
    task->data()->qvel[0] = 0;
    mj_forward(task->model(), task->data());
    const Camera fixed{{0, -1.5, 2}, {1, 0, 0}, {0, 1, 1}};
    expect_seen_where_dmc_camera_sees_it(*task, id(task->model(), mjOBJ_GEOM, "mass"), fixed, 84,
                                         1.5);
  }
}

TEST(SmallTasksFidelity, AcrobotTargetIsNotDrawn) {
  auto task = make_task("acrobot_swingup");
  paint_site_green(const_cast<mjModel*>(task->model()), id(task->model(), mjOBJ_SITE, "target"));
  EXPECT_EQ(green_pixels(task->render(84, 84)).count, 0);
  // The reward still sees the target: at qpos0 both links point up and the tip is on it.
  task->data()->qpos[0] = 0;
  task->data()->qpos[1] = 0;
  mju_zero(task->data()->qvel, task->model()->nv);
  mj_forward(task->model(), task->data());
  EXPECT_NEAR(task->step(Eigen::VectorXf::Zero(1)).reward, 1.0, 1e-6);
}

// Reacher camera 0 straight down from 0.75 m: the finger where that camera sees it.
TEST(SmallTasksFidelity, ReacherTopDownCamera) {
  auto task = make_task("reacher_easy");
  task->reset(1);
  const Camera fixed{{0, 0, 0.75}, {1, 0, 0}, {0, 1, 0}};
  expect_seen_where_dmc_camera_sees_it(*task, id(task->model(), mjOBJ_GEOM, "finger"), fixed, 84,
                                       1.5);
  EXPECT_EQ(task->model()->ncam, 2);
}

}  // namespace
}  // namespace ntk_sac::tasks
