// rostest: sim_node alone, through its real topics and services.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>

#include <cmath>
#include <limits>

#include "graph_helpers.h"
#include "ntk_sac/Action.h"
#include "ntk_sac/GetTaskInfo.h"
#include "ntk_sac/Observation.h"
#include "ntk_sac/Reset.h"
#include "ntk_sac/TaskInfo.h"
#include "ntk_sac/Transition.h"

using ntk_sac::test::Collector;

namespace {

class SimNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ros::service::waitForService("/sim/get_task_info", ros::Duration(20)));
    ASSERT_TRUE(info_.wait_any(10));
    ASSERT_TRUE(ntk_sac::test::wait_subscribers(action_pub_));
    ASSERT_TRUE(obs_.wait_any(10));
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(10);
    while (transitions_.publishers() == 0 && ros::WallTime::now() < end)
      ros::WallDuration(0.01).sleep();
    ros::WallDuration(0.2).sleep();
  }

  /// The simulator's current observation, as it last published it.
  ntk_sac::Observation current() {
    ntk_sac::GetTaskInfo srv;
    EXPECT_TRUE(ros::service::call("/sim/get_task_info", srv));
    const long i = obs_.wait_for(
        [&](const ntk_sac::Observation& o) {
          return o.episode == srv.response.episode && o.step == srv.response.step;
        },
        5.0);
    EXPECT_GE(i, 0);
    return obs_.at(i);
  }
  ntk_sac::GetTaskInfo::Response counters() {
    ntk_sac::GetTaskInfo srv;
    EXPECT_TRUE(ros::service::call("/sim/get_task_info", srv));
    return srv.response;
  }
  void send(const ntk_sac::Observation& o, std::vector<float> a) {
    ntk_sac::Action msg;
    msg.episode = o.episode;
    msg.step = o.step;
    msg.action = std::move(a);
    action_pub_.publish(msg);
  }

  ros::NodeHandle nh_{"/sim"};
  Collector<ntk_sac::TaskInfo> info_{nh_, "task_info"};
  Collector<ntk_sac::Observation> obs_{nh_, "observation"};
  Collector<ntk_sac::Transition> transitions_{nh_, "transition"};
  ros::Publisher action_pub_ = nh_.advertise<ntk_sac::Action>("action", 10);
};

TEST_F(SimNodeTest, LatchedTaskInfo) {
  const ntk_sac::TaskInfo info = info_.at(0);
  EXPECT_EQ(info.task, "cartpole_swingup");
  EXPECT_EQ(info.obs_dim, 5u);
  EXPECT_EQ(info.action_dim, 1u);
  EXPECT_EQ(info.action_low, std::vector<float>{-1.0f});
  EXPECT_EQ(info.action_high, std::vector<float>{1.0f});
  EXPECT_EQ(info.episode_length, 1000u);
  EXPECT_DOUBLE_EQ(info.step_duration, 0.01);
  EXPECT_EQ(info.world_frame, "world");
  EXPECT_FALSE(info.body_frames.empty());
  EXPECT_TRUE(info.lockstep);
  EXPECT_EQ(info.seed, 3u);
}

TEST_F(SimNodeTest, LockstepOneStepPerAction) {
  ntk_sac::Observation o = current();
  ASSERT_FALSE(o.episode_over);
  const std::uint64_t steps0 = counters().total_steps;
  for (int k = 0; k < 50; ++k) {
    const std::size_t from_obs = obs_.size(), from_tr = transitions_.size();
    send(o, {k % 2 ? 0.5f : -0.5f});
    const long i = obs_.wait_for(
        [&](const ntk_sac::Observation& n) {
          return n.episode == o.episode && n.step == o.step + 1;
        },
        5.0, from_obs);
    ASSERT_GE(i, 0) << "no observation for step " << o.step + 1;
    const ntk_sac::Observation next = obs_.at(i);
    EXPECT_NEAR((next.header.stamp - o.header.stamp).toSec(), 0.01, 1e-6);
    EXPECT_EQ(next.header.frame_id, "world");
    ASSERT_EQ(next.observation.size(), 5u);
    EXPECT_GE(next.reward, 0.0);
    EXPECT_LE(next.reward, 1.0);
    const long t = transitions_.wait_for(
        [&](const ntk_sac::Transition& tr) { return tr.step == o.step; }, 5.0, from_tr);
    ASSERT_GE(t, 0);
    const ntk_sac::Transition tr = transitions_.at(t);
    EXPECT_EQ(tr.episode, o.episode);
    EXPECT_EQ(tr.observation, o.observation);
    EXPECT_EQ(tr.next_observation, next.observation);
    EXPECT_EQ(tr.action, std::vector<float>{k % 2 ? 0.5f : -0.5f});
    EXPECT_DOUBLE_EQ(tr.reward, next.reward);
    EXPECT_EQ(tr.task, "cartpole_swingup");
    o = next;
  }
  // Exactly one step per action: no step was taken on its own.
  EXPECT_EQ(counters().total_steps, steps0 + 50);
  ros::WallDuration(0.3).sleep();
  EXPECT_EQ(counters().total_steps, steps0 + 50);
}

TEST_F(SimNodeTest, BadActionsRejectedNeverStep) {
  const ntk_sac::Observation o = current();
  const auto before = counters();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  send(o, {});            // wrong length
  send(o, {0.1f, 0.2f});  // wrong length
  send(o, {nan});         // NaN
  send(o, {-inf});        // inf
  ntk_sac::Observation stale = o;
  stale.step = o.step + 5;
  send(stale, {0.0f});  // a step that is not the current one
  stale.step = o.step;
  stale.episode = o.episode + 1;
  send(stale, {0.0f});  // another episode
  ros::WallTime end = ros::WallTime::now() + ros::WallDuration(5);
  while (counters().rejected_actions < before.rejected_actions + 6 && ros::WallTime::now() < end) {
    ros::WallDuration(0.02).sleep();
  }
  const auto after = counters();
  EXPECT_EQ(after.rejected_actions, before.rejected_actions + 6);
  EXPECT_EQ(after.total_steps, before.total_steps);
  EXPECT_EQ(after.step, o.step);
  EXPECT_EQ(after.episode, o.episode);

  // Out of range: clipped, counted, and it steps.
  const std::size_t from_tr = transitions_.size();
  send(o, {5.0f});
  const long t = transitions_.wait_for(
      [&](const ntk_sac::Transition& tr) { return tr.step == o.step; }, 5.0, from_tr);
  ASSERT_GE(t, 0);
  EXPECT_EQ(transitions_.at(t).action, std::vector<float>{1.0f});
  const auto clipped = counters();
  EXPECT_EQ(clipped.clipped_actions, before.clipped_actions + 1);
  EXPECT_EQ(clipped.total_steps, before.total_steps + 1);

  // The same action again is now stale and rejected.
  send(o, {0.0f});
  end = ros::WallTime::now() + ros::WallDuration(5);
  while (counters().rejected_actions < after.rejected_actions + 1 && ros::WallTime::now() < end) {
    ros::WallDuration(0.02).sleep();
  }
  EXPECT_EQ(counters().rejected_actions, after.rejected_actions + 1);
  EXPECT_EQ(counters().total_steps, before.total_steps + 1);
}

TEST_F(SimNodeTest, ResetWithSeedIsDeterministicAndTimeMovesOn) {
  const ntk_sac::Observation o = current();
  ntk_sac::Reset a, b, c;
  a.request.use_seed = true;
  a.request.seed = 11;
  ASSERT_TRUE(ros::service::call("/sim/reset", a));
  ASSERT_TRUE(a.response.success) << a.response.message;
  EXPECT_EQ(a.response.observation.step, 0u);
  EXPECT_EQ(a.response.observation.episode, o.episode + 1);
  EXPECT_GT(a.response.observation.header.stamp, o.header.stamp);
  // Steps taken in between do not matter: the same seed gives the same initial state.
  send(a.response.observation, {0.3f});
  ASSERT_GE(obs_.wait_for([&](const ntk_sac::Observation& n) {
    return n.episode == a.response.observation.episode && n.step == 1;
  }),
            0);
  b.request = a.request;
  ASSERT_TRUE(ros::service::call("/sim/reset", b));
  EXPECT_EQ(b.response.observation.observation, a.response.observation.observation);
  EXPECT_EQ(b.response.observation.episode, a.response.observation.episode + 1);
  EXPECT_GT(b.response.observation.header.stamp, a.response.observation.header.stamp);
  c.request.use_seed = false;
  ASSERT_TRUE(ros::service::call("/sim/reset", c));
  EXPECT_NE(c.response.observation.observation, b.response.observation.observation);
  // The reset observation is published, and an action for it steps.
  ASSERT_GE(obs_.wait_for([&](const ntk_sac::Observation& n) {
    return n.episode == c.response.observation.episode && n.step == 0;
  }),
            0);
  send(c.response.observation, {0.0f});
  EXPECT_GE(obs_.wait_for([&](const ntk_sac::Observation& n) {
    return n.episode == c.response.observation.episode && n.step == 1;
  }),
            0);
}

TEST_F(SimNodeTest, ClockAndTfFollowTheSteps) {
  Collector<rosgraph_msgs::Clock> clock(nh_, "/clock");
  Collector<tf2_msgs::TFMessage> tf(nh_, "/tf");
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(10);
  while ((clock.publishers() == 0 || tf.publishers() == 0) && ros::WallTime::now() < end) {
    ros::WallDuration(0.01).sleep();
  }
  ros::WallDuration(0.3).sleep();  // the publisher side learns about the new subscribers
  ntk_sac::Observation o = current();
  send(o, {0.0f});
  ASSERT_GE(tf.wait_for([&](const tf2_msgs::TFMessage& m) {
    return !m.transforms.empty() && m.transforms[0].header.stamp > o.header.stamp;
  }),
            0);
  ASSERT_GE(clock.wait_for([&](const rosgraph_msgs::Clock& c) { return c.clock > o.header.stamp; }),
            0);
  const tf2_msgs::TFMessage m = tf.last();
  const ntk_sac::TaskInfo info = info_.at(0);
  // Every body, then the camera's optical frame (a child of the world body here).
  ASSERT_EQ(m.transforms.size(), info.body_frames.size() + 1);
  EXPECT_EQ(m.transforms.back().child_frame_id, info.camera_frame);
  EXPECT_EQ(m.transforms.back().header.frame_id, "world");
  for (std::size_t i = 0; i < info.body_frames.size(); ++i) {
    const auto& t = m.transforms[i];
    EXPECT_EQ(t.header.frame_id, "world");
    EXPECT_EQ(t.child_frame_id, info.body_frames[i]);
    const auto& q = t.transform.rotation;
    EXPECT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, 1e-6);
  }
}

TEST_F(SimNodeTest, ImageOnlyWhenSubscribed) {
  Collector<sensor_msgs::Image> image(nh_, "camera/image_raw");
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(10);
  while (image.publishers() == 0 && ros::WallTime::now() < end) ros::WallDuration(0.01).sleep();
  ros::WallDuration(0.3).sleep();
  ntk_sac::Observation o = current();
  send(o, {0.0f});
  ASSERT_TRUE(image.wait_any(20.0)) << "no image (EGL rendering unavailable?)";
  const sensor_msgs::Image img = image.at(0);
  EXPECT_EQ(img.encoding, "rgb8");
  EXPECT_EQ(img.width, 84u);
  EXPECT_EQ(img.height, 84u);
  EXPECT_EQ(img.step, 84u * 3);
  EXPECT_EQ(img.data.size(), 84u * 84u * 3u);
}

// A simulator of our own in namespace `ns` with extra private parameters; stopped with SIGINT.
class OwnSimulator {
 public:
  OwnSimulator(const std::string& ns, std::vector<std::string> params) {
    std::vector<std::string> args{ntk_sac::test::sibling("sim_node").string(), "__name:=sim",
                                  "__ns:=" + ns, "_publish_clock:=false", "_publish_tf:=false"};
    args.insert(args.end(), params.begin(), params.end());
    pid_ = ntk_sac::test::spawn(args);
  }
  ~OwnSimulator() {
    kill(pid_, SIGINT);
    ntk_sac::test::wait_exit(pid_, 10.0);
  }

 private:
  pid_t pid_;
};

TEST(SimNodeModes, FreeRunningStepsAtTheRealtimeFactorWithoutActions) {
  // cartpole: 0.01 s per step; at realtime_factor 2, 200 steps per wall second, no action needed.
  OwnSimulator sim("/free", {"_lockstep:=false", "_realtime_factor:=2.0"});
  ros::NodeHandle nh("/free");
  Collector<ntk_sac::Observation> obs(nh, "observation", 100000);
  ASSERT_TRUE(obs.wait_any(20.0));
  const std::size_t first = obs.size();
  const ros::WallTime start = ros::WallTime::now();
  ros::WallDuration(2.0).sleep();
  const double seconds = (ros::WallTime::now() - start).toSec();
  const double rate = double(obs.size() - first) / seconds;
  EXPECT_GT(rate, 100.0) << "free running at " << rate << " steps/s";
  EXPECT_LT(rate, 260.0) << "free running at " << rate << " steps/s";
  // Steps are consecutive and simulated time advances 0.01 s per step.
  const ntk_sac::Observation a = obs.at(obs.size() - 2), b = obs.at(obs.size() - 1);
  if (a.episode == b.episode) {
    EXPECT_EQ(b.step, a.step + 1);
    EXPECT_NEAR((b.header.stamp - a.header.stamp).toSec(), 0.01, 1e-6);
  }
}

TEST(SimNodeModes, MaxRateCapsLockstepSteps) {
  OwnSimulator sim("/capped", {"_max_rate:=50"});
  ros::NodeHandle nh("/capped");
  Collector<ntk_sac::Observation> obs(nh, "observation", 100000);
  ros::Publisher action = nh.advertise<ntk_sac::Action>("action", 10);
  ASSERT_TRUE(obs.wait_any(20.0));
  ASSERT_TRUE(ntk_sac::test::wait_subscribers(action));
  // An agent that answers at once: the simulator still takes at most 50 steps per second.
  const ros::WallTime start = ros::WallTime::now();
  std::uint32_t steps = 0;
  std::size_t seen = 0;
  while ((ros::WallTime::now() - start).toSec() < 2.0) {
    const long i = obs.wait_for([](const ntk_sac::Observation&) { return true; }, 1.0, seen);
    if (i < 0) continue;
    seen = std::size_t(i) + 1;
    const ntk_sac::Observation o = obs.at(std::size_t(i));
    if (o.episode_over) continue;
    ntk_sac::Action a;
    a.episode = o.episode;
    a.step = o.step;
    a.action = {0.5f};
    action.publish(a);
    steps = std::max(steps, o.step);
  }
  const double rate = double(steps) / (ros::WallTime::now() - start).toSec();
  EXPECT_GT(rate, 25.0) << rate;
  EXPECT_LT(rate, 60.0) << rate;
}

TEST(SimNodeModes, LockstepResendsTheFrameWithTheObservation) {
  // No action comes: every resend_period the simulator sends the observation again, and its
  // camera frame with it (stamped alike), so a pixel agent that lost either can still answer.
  OwnSimulator sim("/resend", {"_resend_period:=0.2"});
  ros::NodeHandle nh("/resend");
  Collector<ntk_sac::Observation> obs(nh, "observation", 1000);
  Collector<sensor_msgs::Image> image(nh, "camera/image_raw", 1000);
  ASSERT_TRUE(obs.wait_any(20.0));
  ASSERT_TRUE(image.wait_any(20.0)) << "no image (EGL rendering unavailable?)";
  const std::size_t frames = image.size();
  ros::WallDuration(1.5).sleep();
  ASSERT_GE(image.size(), frames + 3) << "frames resent in 1.5 s at a resend_period of 0.2 s";
  const sensor_msgs::Image last = image.at(image.size() - 1);
  const ntk_sac::Observation o = obs.at(obs.size() - 1);
  EXPECT_EQ(o.step, 0u) << "no action was sent: still the first step";
  EXPECT_EQ(last.header.stamp, o.header.stamp) << "the resent frame is the observation's";
  EXPECT_EQ(last.data, image.at(0).data) << "the same state renders the same frame";
}

// Values a ROS duration or a frame buffer cannot hold are refused at start, named.
TEST(SimNodeParameters, OutOfRangeOnesAreNamed) {
  using ntk_sac::test::expect_node_refuses;
  expect_node_refuses("sim_node", {"_lockstep:=false", "_realtime_factor:=1e300"},
                      "realtime_factor is 1e+300: must be in [0.001, 1000]");
  expect_node_refuses("sim_node", {"_lockstep:=false", "_realtime_factor:=1e-300"},
                      "realtime_factor is 1e-300: must be in [0.001, 1000]");
  expect_node_refuses("sim_node", {"_image_width:=20000"}, "image_width is 20000");
  expect_node_refuses("sim_node", {"_max_rate:=1e-300"}, "max_rate is 1e-300");
  expect_node_refuses("sim_node", {"_resend_period:=1e300"}, "resend_period is 1e+300");
}

}  // namespace

int main(int argc, char** argv) {
  return ntk_sac::test::run_graph_tests(argc, argv, "sim_node_test", 1);
}
