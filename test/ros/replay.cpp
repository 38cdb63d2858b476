// rostest: pretrain.launch with play:=BAG, its rosbag play options as they are by default
// (replay.test adds only --immediate, the fastest pacing rosbag play has): every transition of the
// bag reaches pretrain_node's buffer. Then ~clear_buffer empties it, and a stream with lost and
// repeated steps is reported as such and paired only across consecutive steps.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <string>
#include <vector>

#include "graph_helpers.h"
#include "ntk_sac/PretrainCritic.h"
#include "ntk_sac/Transition.h"
#include "ntk_sac/bag/transition_bag.h"

namespace {

const char* const kService = "/pretrain/pretrain_critic";
const char* const kClear = "/pretrain/clear_buffer";

ntk_sac::PretrainCritic buffered_request(const std::string& output) {
  ntk_sac::PretrainCritic srv;  // no bags: the buffer
  srv.request.task = "cartpole_swingup";
  srv.request.lr = 1e-9;
  srv.request.epochs = 1;
  srv.request.batch = 1024;
  srv.request.hidden = {16, 16};
  srv.request.output = output;
  return srv;
}

TEST(Replay, EveryTransitionOfTheBagArrivesAndClearEmptiesTheBuffer) {
  std::string bag;
  ASSERT_TRUE(ros::param::get("~bag", bag));
  const ntk_sac::bag::ReadResult read = ntk_sac::bag::read_transitions({bag});
  const ntk_sac::pretrain::Experience want = ntk_sac::bag::read_experience({bag});
  ASSERT_EQ(read.transitions.size(), 10000u) << bag;

  ASSERT_TRUE(ros::service::waitForService(kService, ros::Duration(30)));
  // rosbag play stays alive after the bag (pretrain.launch's keep-alive), so the buffer is
  // asked, with requests of 0 epochs, until it holds the bag or stops growing for 3 s.
  ntk_sac::PretrainCritic srv;
  std::uint64_t last = 0;
  int unchanged = 0;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(120);
  while (ros::WallTime::now() < end) {
    srv = buffered_request("replayed.safetensors");
    srv.request.epochs = 0;
    srv.request.given = {"epochs"};
    ASSERT_TRUE(ros::service::call(kService, srv));
    const std::uint64_t got = srv.response.success ? srv.response.transitions : 0;
    if (got == read.transitions.size()) break;
    unchanged = got > 0 && got == last ? unchanged + 1 : 0;
    if (unchanged == 3) break;
    last = got;
    ros::WallDuration(1.0).sleep();
  }
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_EQ(srv.response.transitions, 10000u);
  EXPECT_EQ(srv.response.pairs, static_cast<std::uint64_t>(want.num_pairs()));
  EXPECT_EQ(srv.response.missing_steps, 0u);
  EXPECT_EQ(srv.response.repeated_steps, 0u);
  EXPECT_EQ(srv.response.message.find("warning"), std::string::npos) << srv.response.message;

  // ~clear_buffer: the next request without bags has nothing to work on.
  std_srvs::Trigger clear;
  ASSERT_TRUE(ros::service::call(kClear, clear));
  EXPECT_TRUE(clear.response.success);
  EXPECT_EQ(clear.response.message, "cleared 10000 buffered transitions");
  ntk_sac::PretrainCritic empty = buffered_request("empty.safetensors");
  ASSERT_TRUE(ros::service::call(kService, empty));
  EXPECT_FALSE(empty.response.success);
  EXPECT_NE(empty.response.message.find("no transitions buffered"), std::string::npos)
      << empty.response.message;

  // Episodes 0 and 1 of the bag with episode 0's steps 10-12 lost and episode 1's step 50 sent
  // twice: 1997 distinct steps; pairs only across consecutive steps, so episode 0 loses (9, 10)
  // to (12, 13): 995 + 999 pairs.
  ros::NodeHandle nh;
  ros::Publisher pub = nh.advertise<ntk_sac::Transition>("/transition", 10000);
  ASSERT_TRUE(ntk_sac::test::wait_subscribers(pub, 1, 10.0));
  std::uint32_t seq = 0;
  for (const auto& t : read.transitions) {
    if (t.episode > 1 || (t.episode == 0 && t.step >= 10 && t.step <= 12)) continue;
    pub.publish(ntk_sac::bag::to_message(t, ros::Time(1), seq++));
    if (t.episode == 1 && t.step == 50)
      pub.publish(ntk_sac::bag::to_message(t, ros::Time(1), seq++));
  }
  ros::WallDuration(2.0).sleep();
  ntk_sac::PretrainCritic gaps = buffered_request("gaps.safetensors");
  ASSERT_TRUE(ros::service::call(kService, gaps));
  ASSERT_TRUE(gaps.response.success) << gaps.response.message;
  EXPECT_EQ(gaps.response.transitions, 1997u);
  EXPECT_EQ(gaps.response.pairs, 995u + 999u);
  EXPECT_EQ(gaps.response.missing_steps, 3u);
  EXPECT_EQ(gaps.response.repeated_steps, 1u);
  EXPECT_NE(gaps.response.message.find("warning: 3 steps missing from 2 buffered episodes (first: "
                                       "episode 0 steps 10-12)"),
            std::string::npos)
      << gaps.response.message;
  EXPECT_NE(gaps.response.message.find("1 buffered (episode, step) received more than once"),
            std::string::npos)
      << gaps.response.message;
}

}  // namespace

int main(int argc, char** argv) {
  return ntk_sac::test::run_graph_tests(argc, argv, "replay_test", 2);
}
