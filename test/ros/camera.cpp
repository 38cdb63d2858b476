// rostest: sim_node's camera as a ROS user finds it, through image_transport's names
// (camera/image_raw, camera/camera_info) and tf2: an idle lockstep simulator gives the current
// image at once; its frame_id is a REP 103 optical frame on tf; camera_info is MuJoCo's pinhole
// (fovy, image size); and a point of the cart body, placed through tf and projected with
// camera_info's K, lands where the rendered image shows it.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "graph_helpers.h"
#include "ntk_sac/Action.h"
#include "ntk_sac/Observation.h"
#include "ntk_sac/TaskInfo.h"
#include "ntk_sac/tasks/task.h"

using ntk_sac::test::Collector;

namespace {

constexpr int kWidth = 320, kHeight = 240;  // camera.test's image size (not square on purpose)

struct Pixel {
  double u = 0, v = 0;  // column, row; pixel centres at integers (ROS and OpenCV)
  int count = 0;
};

// The cart in the image: the rows where the cart's colour (material "self", orange-brown, on the
// blue sky and floor) is widest. The pole, of the same colour, hangs from the cart's centre and
// is narrow: its rows are left out, and within the cart's rows it hides inside the box.
Pixel cart_pixel(const sensor_msgs::Image& img) {
  auto orange = [&](int row, int col) {
    const std::uint8_t* p = &img.data[std::size_t(row) * img.step + 3 * std::size_t(col)];
    return p[0] > 90 && p[0] > p[1] && p[1] > p[2] && p[0] - p[2] > 50;
  };
  std::vector<int> width(img.height, 0);
  int widest = 0;
  for (int row = 0; row < int(img.height); ++row) {
    for (int col = 0; col < int(img.width); ++col) width[row] += orange(row, col);
    widest = std::max(widest, width[row]);
  }
  Pixel px;
  for (int row = 0; row < int(img.height); ++row) {
    if (widest == 0 || width[row] < 0.6 * widest) continue;
    for (int col = 0; col < int(img.width); ++col) {
      if (!orange(row, col)) continue;
      px.u += col;
      px.v += row;
      ++px.count;
    }
  }
  if (px.count > 0) {
    px.u /= px.count;
    px.v /= px.count;
  }
  return px;
}

class CameraTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(info_.wait_any(20)); }

  ros::NodeHandle nh_{"/cam"};
  Collector<ntk_sac::TaskInfo> info_{nh_, "task_info"};
};

TEST_F(CameraTest, ImageTfAndCameraInfoAgree) {
  const ntk_sac::TaskInfo task = info_.at(0);
  EXPECT_EQ(task.camera_frame, task.camera + "_optical_frame");
  tf2_ros::Buffer tf;
  tf2_ros::TransformListener listener(tf);
  // Subscribed to an idle lockstep simulator (no agent): the current image and camera_info come
  // at once.
  Collector<sensor_msgs::Image> images(nh_, "camera/image_raw");
  Collector<sensor_msgs::CameraInfo> infos(nh_, "camera/camera_info");
  ASSERT_TRUE(images.wait_any(20.0)) << "no image from the idle simulator (EGL unavailable?)";
  ASSERT_TRUE(infos.wait_any(10.0)) << "no camera_info from the idle simulator";
  const sensor_msgs::Image first = images.at(0);
  EXPECT_EQ(first.header.frame_id, task.camera_frame);
  EXPECT_EQ(first.encoding, "rgb8");
  ASSERT_EQ(first.width, unsigned(kWidth));
  ASSERT_EQ(first.height, unsigned(kHeight));

  // camera_info: MuJoCo's vertical fovy over the image height, square pixels, centred.
  const sensor_msgs::CameraInfo ci = infos.at(0);
  EXPECT_EQ(ci.header.frame_id, task.camera_frame);
  EXPECT_EQ(ci.width, first.width);
  EXPECT_EQ(ci.height, first.height);
  const auto model_task = ntk_sac::tasks::make_task(task.task);
  const double fovy = model_task->model()->cam_fovy[model_task->camera_id()];
  const double f = 0.5 * kHeight / std::tan(0.5 * fovy * M_PI / 180.0);
  EXPECT_NEAR(ci.K[0], f, 1e-9);
  EXPECT_NEAR(ci.K[4], f, 1e-9);
  EXPECT_DOUBLE_EQ(ci.K[2], 0.5 * (kWidth - 1));
  EXPECT_DOUBLE_EQ(ci.K[5], 0.5 * (kHeight - 1));
  EXPECT_DOUBLE_EQ(ci.K[8], 1.0);
  EXPECT_DOUBLE_EQ(ci.P[0], f);
  EXPECT_EQ(ci.D, std::vector<double>(5, 0.0));

  // The optical frame on tf at the image's stamp, REP 103: the fixed camera looks along world +y
  // with world +x to its right and world +z up, so optical z = +y, x = +x, y = -z.
  std::string error;
  ASSERT_TRUE(tf.canTransform(task.camera_frame, task.world_frame, first.header.stamp,
                              ros::Duration(10.0), &error))
      << error;
  const auto world_in_optical =
      tf.lookupTransform(task.camera_frame, task.world_frame, first.header.stamp);
  const auto& q = world_in_optical.transform.rotation;
  const Eigen::Matrix3d r = Eigen::Quaterniond(q.w, q.x, q.y, q.z).toRotationMatrix();
  EXPECT_TRUE(r.col(1).isApprox(Eigen::Vector3d(0, 0, 1), 1e-6)) << r;   // world y: optical z
  EXPECT_TRUE(r.col(0).isApprox(Eigen::Vector3d(1, 0, 0), 1e-6)) << r;   // world x: optical x
  EXPECT_TRUE(r.col(2).isApprox(Eigen::Vector3d(0, -1, 0), 1e-6)) << r;  // world z: optical -y

  // Push the cart to the right, then brake: it stops away from the image centre.
  Collector<ntk_sac::Observation> obs(nh_, "observation");
  ros::Publisher action = nh_.advertise<ntk_sac::Action>("action", 10);
  ASSERT_TRUE(ntk_sac::test::wait_subscribers(action));
  ASSERT_TRUE(obs.wait_any(10.0));
  ntk_sac::Observation o = obs.last();
  for (int k = 0; k < 60; ++k) {
    ntk_sac::Action a;
    a.episode = o.episode;
    a.step = o.step;
    a.action = {k < 30 ? 1.0f : -1.0f};
    const std::size_t from = obs.size();
    action.publish(a);
    const long i = obs.wait_for([&](const ntk_sac::Observation& n) { return n.step == o.step + 1; },
                                10.0, from);
    ASSERT_GE(i, 0) << "no observation after step " << o.step;
    o = obs.at(std::size_t(i));
  }
  const long last = images.wait_for(
      [&](const sensor_msgs::Image& img) { return img.header.stamp == o.header.stamp; }, 10.0);
  ASSERT_GE(last, 0) << "no image of the last step";
  const sensor_msgs::Image img = images.at(std::size_t(last));

  // The centre of the cart's face towards the camera, a point of the cart body (its box geom is
  // centred on the body, half depth geom_size[1] along the body's -y), through tf and K onto the
  // image. (The body's origin itself lies half a box deeper: its projection is ~2.5 px nearer
  // the image centre than the face the image shows.)
  ASSERT_TRUE(
      tf.canTransform(task.camera_frame, "cart", img.header.stamp, ros::Duration(10.0), &error))
      << error;
  const auto cart = tf.lookupTransform(task.camera_frame, "cart", img.header.stamp);
  const mjModel* m = model_task->model();
  const int box = mj_name2id(m, mjOBJ_GEOM, "cart");
  ASSERT_GE(box, 0);
  const auto& t = cart.transform.translation;
  const auto& cq = cart.transform.rotation;
  const Eigen::Vector3d p = Eigen::Quaterniond(cq.w, cq.x, cq.y, cq.z) *
                                Eigen::Vector3d(0, -m->geom_size[3 * box + 1], 0) +
                            Eigen::Vector3d(t.x, t.y, t.z);
  ASSERT_GT(p.z(), 0.0) << "the cart is behind the camera";
  const double u = ci.K[0] * p.x() / p.z() + ci.K[2];
  const double v = ci.K[4] * p.y() / p.z() + ci.K[5];
  const Pixel seen = cart_pixel(img);
  ASSERT_GT(seen.count, 50) << "the cart is not in the image";
  EXPECT_GT(std::abs(u - ci.K[2]), 20.0) << "the cart should have moved off the image centre";
  EXPECT_NEAR(seen.u, u, 2.0) << "cart face at x " << p.x() << " depth " << p.z();
  EXPECT_NEAR(seen.v, v, 2.0);
  std::printf("[ measure  ] cart projected to (%.2f, %.2f), seen at (%.2f, %.2f) (%d px)\n", u, v,
              seen.u, seen.v, seen.count);
}

}  // namespace

int main(int argc, char** argv) {
  return ntk_sac::test::run_graph_tests(argc, argv, "camera_test", 2);
}
