// rostest: pretrain_node alone, through its real service and topics. The test writes its own
// experience bags (bag library, random policy) into a temporary directory.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "graph_helpers.h"
#include "ntk_sac/Action.h"
#include "ntk_sac/PretrainCritic.h"
#include "ntk_sac/PretrainProgress.h"
#include "ntk_sac/Transition.h"
#include "ntk_sac/bag/transition_bag.h"
#include "ntk_sac/pretrain/critic_io.h"
#include "ntk_sac/pretrain/experience.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/pretrain/pixel_critic.h"
#include "ntk_sac/pretrain/pretrainer.h"
#include "ntk_sac/tasks/image.h"

namespace fs = std::filesystem;
using ntk_sac::test::Collector;

namespace {

const char* const kService = "/pretrain/pretrain_critic";
// The node's presets (test/ros/presets): cartpole_swingup's differs from the defaults in a and
// epochs; pendulum_swingup's has a key no preset may have.
constexpr double kPresetA = 2.5;
constexpr int kPresetEpochs = 3;

/// Transitions of `episodes` random episodes of `task`, cut to the first `max` (0: all).
std::vector<ntk_sac::pretrain::Transition> collect(const std::string& task, int episodes,
                                                   std::size_t max, std::uint64_t seed) {
  ntk_sac::pretrain::CollectOptions o;
  o.task = task;
  o.episodes = episodes;
  o.seed = seed;
  std::vector<ntk_sac::pretrain::Transition> out;
  ntk_sac::pretrain::collect_random(o, [&](const ntk_sac::pretrain::Transition& t) {
    if (max == 0 || out.size() < max) out.push_back(t);
  });
  return out;
}

void write_bag(const std::string& path, const std::vector<ntk_sac::pretrain::Transition>& ts,
               const std::string& topic = ntk_sac::bag::kDefaultTopic) {
  ntk_sac::bag::TransitionBagWriter w(path, topic);
  for (const auto& t : ts) w.write(t);
  w.close();
}

/// The first `bytes` bytes of `from` (a bag cut short, as by a crash or a full disk).
void truncate_copy(const std::string& from, const std::string& to, std::uintmax_t bytes) {
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  fs::resize_file(to, bytes);
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

class PretrainNodeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    char tmpl[] = "/tmp/ntk_sac_rostest_pretrain_bags_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    small_bag_ = dir_ + "/cartpole_small.bag";
    large_bag_ = dir_ + "/cartpole_large.bag";
    other_bag_ = dir_ + "/pendulum.bag";
    write_bag(small_bag_, collect("cartpole_swingup", 1, 400, 1));
    write_bag(large_bag_, collect("cartpole_swingup", 2, 0, 2));
    write_bag(other_bag_, collect("pendulum_swingup", 1, 200, 3));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  void SetUp() override {
    ASSERT_TRUE(ros::service::waitForService(kService, ros::Duration(20)));
    ASSERT_TRUE(ros::param::get("~output_dir", output_dir_));
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(10);
    while (progress_.publishers() == 0 && ros::WallTime::now() < end)
      ros::WallDuration(0.01).sleep();
    ASSERT_GT(progress_.publishers(), 0u);
    ros::WallDuration(0.2).sleep();
  }

  /// A small valid request on the small bag (tiny critic, finite learning rate).
  ntk_sac::PretrainCritic small_request(const std::string& output) {
    ntk_sac::PretrainCritic srv;
    srv.request.bags = {small_bag_};
    srv.request.task = "cartpole_swingup";
    srv.request.lr = 1e-9;
    srv.request.epochs = 2;
    srv.request.batch = 64;
    srv.request.hidden = {32, 32};
    srv.request.seed = 7;
    srv.request.output = output;
    return srv;
  }

  /// Calls the service with a request that must be refused before any work.
  void expect_refused(ntk_sac::PretrainCritic srv, const std::string& reason) {
    SCOPED_TRACE(reason);
    const std::size_t progress_before = progress_.size();
    const std::string out = srv.request.output;
    ASSERT_TRUE(ros::service::call(kService, srv));
    EXPECT_FALSE(srv.response.success);
    EXPECT_NE(srv.response.message.find("refused"), std::string::npos) << srv.response.message;
    EXPECT_NE(srv.response.message.find(reason), std::string::npos) << srv.response.message;
    EXPECT_TRUE(srv.response.checkpoint.empty());
    ros::WallDuration(0.2).sleep();
    EXPECT_EQ(progress_.size(), progress_before) << "a refused request published progress";
    if (!out.empty() && fs::path(out).is_relative()) {
      EXPECT_FALSE(fs::exists(fs::path(output_dir_) / out));
    }
  }

  static std::string dir_, small_bag_, large_bag_, other_bag_;
  ros::NodeHandle nh_;
  std::string output_dir_;
  Collector<ntk_sac::PretrainProgress> progress_{nh_, "/pretrain/pretrain_progress"};
};

std::string PretrainNodeTest::dir_, PretrainNodeTest::small_bag_, PretrainNodeTest::large_bag_,
    PretrainNodeTest::other_bag_;

void expect_metrics(const ntk_sac::NtkMetrics& got, const ntk_sac::pretrain::NtkMetrics& want) {
  EXPECT_EQ(got.n, static_cast<std::uint32_t>(want.n));
  EXPECT_NEAR(got.mean_diagonal, want.mean_diagonal, 1e-9 * std::abs(want.mean_diagonal));
  EXPECT_NEAR(got.mean_abs_offdiagonal, want.mean_abs_off_diagonal,
              1e-9 * std::abs(want.mean_abs_off_diagonal));
  EXPECT_NEAR(got.ratio, want.ratio, 1e-9 * std::abs(want.ratio));
  EXPECT_DOUBLE_EQ(got.condition_fraction, want.condition7_fraction);
  EXPECT_DOUBLE_EQ(got.effective_rank, want.effective_rank);
}

TEST_F(PretrainNodeTest, CheckpointMetricsAreThoseOfNtk) {
  ntk_sac::PretrainCritic srv = small_request("small/critic.safetensors");
  srv.request.heatmap = "small/ntk_before_after.png";
  const std::size_t progress_before = progress_.size();
  ASSERT_TRUE(ros::service::call(kService, srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  const fs::path expected =
      fs::weakly_canonical(fs::path(output_dir_) / "small/critic.safetensors");
  EXPECT_EQ(srv.response.checkpoint, expected.string());
  ASSERT_TRUE(fs::is_regular_file(srv.response.checkpoint));
  EXPECT_GT(srv.response.wall_time, 0.0);
  for (double v : {srv.response.after.mean_diagonal, srv.response.after.mean_abs_offdiagonal,
                   srv.response.before.mean_diagonal})
    EXPECT_TRUE(std::isfinite(v));
  EXPECT_EQ(srv.response.before.n, 16u);  // the node's probe_n

  // What `ntk_sac ntk --critic <checkpoint> --bag <bag> --n 16` computes (head 1, 16 pairs
  // sampled with seed 0 across the bag: the node's default probe_seed, as the response says).
  const ntk_sac::pretrain::Experience e = ntk_sac::bag::read_experience({small_bag_});
  EXPECT_EQ(srv.response.probe, "random 16 of 400 transitions (seed 0)");
  EXPECT_EQ(srv.response.transitions, 400u);
  EXPECT_EQ(srv.response.pairs, static_cast<std::uint64_t>(e.num_pairs()));
  const auto idx = ntk_sac::pretrain::probe_indices(e, 16, 0);
  const auto x = ntk_sac::pretrain::gather_rows<double>(e.state_action, idx);
  auto critic = ntk_sac::pretrain::load_critic<double>(srv.response.checkpoint);
  EXPECT_EQ(critic.spec.hidden, (std::vector<int>{32, 32}));
  EXPECT_EQ(critic.spec.obs_dim, 5);
  EXPECT_EQ(critic.spec.action_dim, 1);
  const auto m = ntk_sac::pretrain::ntk_metrics(ntk_sac::pretrain::ntk(critic.q[0], x));
  expect_metrics(srv.response.after, m);

  // Steps per head: 2 epochs of ceil(pairs / 64) minibatches.
  const std::int64_t steps = 2 * ((e.num_pairs() + 63) / 64);
  EXPECT_NE(srv.response.message.find("pretrained " + std::to_string(steps) + " steps per head"),
            std::string::npos)
      << srv.response.message;

  // The heatmap: the PNG `ntk_sac ntk --png` writes for the initial (as saved: float32) and the
  // pretrained critic on the same 16 pairs, byte for byte.
  EXPECT_EQ(srv.response.heatmap,
            fs::weakly_canonical(fs::path(output_dir_) / "small/ntk_before_after.png").string());
  ASSERT_TRUE(fs::is_regular_file(srv.response.heatmap));
  auto init = ntk_sac::pretrain::make_critic<double>(critic.spec, 7);
  init.q[0].parameters() = init.q[0].parameters().cast<float>().cast<double>();
  const std::string want = dir_ + "/want_heatmap.png";
  ntk_sac::tasks::write_png(
      want, ntk_sac::pretrain::kernel_heatmap(
                {ntk_sac::pretrain::ntk(init.q[0], x), ntk_sac::pretrain::ntk(critic.q[0], x)}));
  EXPECT_EQ(file_bytes(srv.response.heatmap), file_bytes(want));

  // One progress message for the initial critic (epoch 0), then one per epoch.
  ASSERT_GE(progress_.wait_for([](const ntk_sac::PretrainProgress& p) { return p.epoch == 2; }, 5.0,
                               progress_before),
            0);
  EXPECT_EQ(progress_.size() - progress_before, 3u);
  EXPECT_EQ(progress_.at(progress_before).epoch, 0u);
  const ntk_sac::PretrainProgress first = progress_.at(progress_before + 1);
  EXPECT_EQ(first.epoch, 1u);
  EXPECT_EQ(first.epochs, 2u);
  EXPECT_TRUE(std::isfinite(first.objective));
  EXPECT_GE(first.elapsed, 0.0);
}

TEST_F(PretrainNodeTest, ExplicitValuesOverPresetOverDefaults) {
  // small_request gives lr, epochs and batch; a and b are left at 0.
  ntk_sac::PretrainCritic preset = small_request("precedence/preset.safetensors");
  preset.request.epochs = 0;  // not given: the preset's
  ASSERT_TRUE(ros::service::call(kService, preset));
  ASSERT_TRUE(preset.response.success) << preset.response.message;
  const auto from_preset = ntk_sac::pretrain::load_critic<double>(preset.response.checkpoint);
  EXPECT_EQ(std::stod(from_preset.metadata.at("pretrain.a")), kPresetA);
  EXPECT_EQ(std::stoi(from_preset.metadata.at("pretrain.epochs")), kPresetEpochs);
  EXPECT_EQ(std::stod(from_preset.metadata.at("pretrain.b")),
            ntk_sac::pretrain::PretrainConfig().b);                    // in neither: the default
  EXPECT_EQ(std::stod(from_preset.metadata.at("pretrain.lr")), 1e-9);  // explicit

  // a = 0, named in `given`, is explicit: it beats the preset's a.
  ntk_sac::PretrainCritic zero = small_request("precedence/a0.safetensors");
  zero.request.a = 0;
  zero.request.given = {"a"};
  ASSERT_TRUE(ros::service::call(kService, zero));
  ASSERT_TRUE(zero.response.success) << zero.response.message;
  const auto a0 = ntk_sac::pretrain::load_critic<double>(zero.response.checkpoint);
  EXPECT_EQ(std::stod(a0.metadata.at("pretrain.a")), 0.0);
  EXPECT_EQ(std::stoi(a0.metadata.at("pretrain.epochs")), 2);

  ntk_sac::PretrainCritic unknown = small_request("precedence/unknown.safetensors");
  unknown.request.given = {"lambda"};
  expect_refused(unknown, "given names lambda");
}

TEST_F(PretrainNodeTest, BrokenPresetRefused) {
  ntk_sac::PretrainCritic srv = small_request("broken_preset.safetensors");
  srv.request.bags = {other_bag_};
  srv.request.task = "pendulum_swingup";
  expect_refused(srv, "pendulum_swingup.yaml: unknown key 'lamda'");
  // The service is still there and free.
  ntk_sac::PretrainCritic after = small_request("after_broken_preset.safetensors");
  ASSERT_TRUE(ros::service::call(kService, after));
  EXPECT_TRUE(after.response.success) << after.response.message;
}

TEST_F(PretrainNodeTest, ConcurrentRequestRefused) {
  ntk_sac::PretrainCritic srv = small_request("long.safetensors");
  srv.request.bags = {large_bag_};
  srv.request.epochs = 60;
  srv.request.batch = 16;
  const std::size_t progress_before = progress_.size();
  auto first = std::async(std::launch::async, [srv]() mutable {
    const bool ok = ros::service::call(kService, srv);
    return std::make_pair(ok, srv.response);
  });
  // It is running once its first epoch is reported.
  ASSERT_TRUE(progress_.wait_any(20.0, progress_before));
  ntk_sac::PretrainCritic second = small_request("second.safetensors");
  const ros::WallTime t0 = ros::WallTime::now();
  ASSERT_TRUE(ros::service::call(kService, second));
  EXPECT_LT((ros::WallTime::now() - t0).toSec(), 2.0) << "the refusal must come at once";
  EXPECT_FALSE(second.response.success);
  EXPECT_NE(second.response.message.find("already running"), std::string::npos)
      << second.response.message;
  EXPECT_FALSE(fs::exists(fs::path(output_dir_) / "second.safetensors"));
  const auto [ok, res] = first.get();
  ASSERT_TRUE(ok);
  EXPECT_TRUE(res.success) << res.message;
  EXPECT_GE(progress_.wait_for([](const ntk_sac::PretrainProgress& p) { return p.epoch == 60; },
                               5.0, progress_before),
            0);
  EXPECT_EQ(progress_.size() - progress_before, 61u);  // epoch 0 (the initial critic), 1..60
  // Free again afterwards.
  ntk_sac::PretrainCritic third = small_request("third.safetensors");
  ASSERT_TRUE(ros::service::call(kService, third));
  EXPECT_TRUE(third.response.success) << third.response.message;
}

TEST_F(PretrainNodeTest, AHeatmapThroughADanglingSymlinkStaysInside) {
  const fs::path outside = fs::path(dir_) / "escaped.png";
  const fs::path link = fs::path(output_dir_) / "linked" / "heatmap.png";
  fs::create_directories(link.parent_path());
  fs::remove(link);
  fs::create_symlink(outside, link);
  ntk_sac::PretrainCritic srv = small_request("linked/critic.safetensors");
  srv.request.heatmap = "linked/heatmap.png";
  ASSERT_TRUE(ros::service::call(kService, srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_FALSE(fs::exists(outside)) << "written through the link, outside output_dir";
  EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(link)));
}

// A pretrain_node with bad parameters stops at once with a message naming the parameter.
TEST(PretrainNodeParameters, BadOnesAreNamed) {
  using ntk_sac::test::expect_node_refuses;
  expect_node_refuses("pretrain_node", {"_config_dir:=/nonexistent"},
                      "config_dir is '/nonexistent', which has no tasks/ directory of presets");
  expect_node_refuses("pretrain_node", {"_hidden:=abc"},
                      "hidden is 'abc': 'abc' is not an integer");
  expect_node_refuses("pretrain_node", {"_hidden:=[64,99999999999]"},
                      "'99999999999' is not an integer");
}

TEST_F(PretrainNodeTest, BadRequestsRefusedBeforeWork) {
  {
    auto srv = small_request("neg_lr.safetensors");
    srv.request.lr = -1e-3;
    expect_refused(srv, "lr must be finite and >= 0");
  }
  {
    auto srv = small_request("nan_a.safetensors");
    srv.request.a = std::numeric_limits<double>::quiet_NaN();
    expect_refused(srv, "must be finite");
  }
  {
    auto srv = small_request("inf_mu.safetensors");
    srv.request.mu = std::numeric_limits<double>::infinity();
    expect_refused(srv, "must be finite");
  }
  {
    // batch is unsigned in the service (0: the preset's); an absurd one is refused.
    auto srv = small_request("big_batch.safetensors");
    srv.request.batch = 2000000;
    expect_refused(srv, "out of range");
  }
  {
    auto srv = small_request("zero_width.safetensors");
    srv.request.hidden = {32, 0};
    expect_refused(srv, "hidden widths");
  }
  {
    auto srv = small_request("bad_activation.safetensors");
    srv.request.activation = "sigmoid";
    expect_refused(srv, "sigmoid");
  }
  // Bags are read by the bag library (bag::read_experience): its messages name the bag.
  {
    auto srv = small_request("missing.safetensors");
    srv.request.bags = {dir_ + "/does_not_exist.bag"};
    expect_refused(srv, dir_ + "/does_not_exist.bag: no such bag file");
  }
  {
    auto srv = small_request("not_a_bag.safetensors");
    const std::string junk = dir_ + "/junk.bag";
    std::FILE* f = std::fopen(junk.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("not a bag\n", f);
    std::fclose(f);
    srv.request.bags = {junk};
    expect_refused(srv, junk + ": not a rosbag v2.0 file");
  }
  {
    // A bag without ntk_sac/Transition messages names what it holds.
    auto srv = small_request("no_transitions.safetensors");
    const std::string path = dir_ + "/actions.bag";
    {
      rosbag::Bag b(path, rosbag::bagmode::Write);
      ntk_sac::Action a;
      a.action = {0.5f};
      b.write("/action", ros::Time(1), a);
    }
    srv.request.bags = {path};
    expect_refused(srv, path +
                            ": no ntk_sac/Transition messages on any topic (topics: /action "
                            "(ntk_sac/Action))");
  }
  {
    // Cut inside the file header: nothing can be recovered.
    auto srv = small_request("stub.safetensors");
    const std::string stub = dir_ + "/stub.bag";
    truncate_copy(small_bag_, stub, 100);
    srv.request.bags = {stub};
    expect_refused(srv, stub + ": truncated or damaged");
  }
  {
    auto srv = small_request("nan.safetensors");
    auto ts = collect("cartpole_swingup", 1, 50, 4);
    ts[7].observation[2] = std::numeric_limits<float>::quiet_NaN();
    const std::string path = dir_ + "/nan.bag";
    write_bag(path, ts);
    srv.request.bags = {path};
    expect_refused(srv, path + ": message 7 has a non-finite observation");
  }
  {
    auto srv = small_request("other_task.safetensors");
    srv.request.bags = {other_bag_};
    expect_refused(srv, other_bag_ +
                            ": message 0 is of task 'pendulum_swingup', expected "
                            "'cartpole_swingup' (as requested)");
  }
  {
    auto srv = small_request("mixed.safetensors");
    srv.request.task.clear();  // the first bag's task is expected of the second
    srv.request.bags = {small_bag_, other_bag_};
    expect_refused(srv, other_bag_ +
                            ": message 0 is of task 'pendulum_swingup', expected "
                            "'cartpole_swingup' (as the first message)");
  }
  {
    auto srv = small_request("heatmap_outside.safetensors");
    srv.request.heatmap = "../outside.png";
    expect_refused(srv, "heatmap ../outside.png is outside the output directory");
  }
  {
    auto srv = small_request("/tmp/ntk_sac_rostest_outside.safetensors");
    expect_refused(srv, "outside the output directory");
    EXPECT_FALSE(fs::exists("/tmp/ntk_sac_rostest_outside.safetensors"));
  }
  {
    auto srv = small_request("../escape.safetensors");
    expect_refused(srv, "outside the output directory");
    EXPECT_FALSE(fs::exists(fs::path(output_dir_).parent_path() / "escape.safetensors"));
  }
  {
    auto srv = small_request("init.safetensors");
    srv.request.init_checkpoint = dir_ + "/no_such_critic.safetensors";
    expect_refused(srv, "does not exist");
  }
}

TEST_F(PretrainNodeTest, HiddenOrActivationContradictingInitCheckpointRefused) {
  // A 32x32 relu critic, saved without pretraining (epochs 0, named in `given`).
  ntk_sac::PretrainCritic init = small_request("init_32x32.safetensors");
  init.request.epochs = 0;
  init.request.given = {"epochs"};
  const std::size_t progress_before = progress_.size();
  ASSERT_TRUE(ros::service::call(kService, init));
  ASSERT_TRUE(init.response.success) << init.response.message;
  // Its "before" message (epoch 0) may arrive after the response: wait for it, so that the
  // refusals below are checked against a quiet topic.
  ASSERT_TRUE(progress_.wait_any(5.0, progress_before));
  const std::string path = init.response.checkpoint;
  {
    auto srv = small_request("contradicts_hidden.safetensors");
    srv.request.init_checkpoint = path;
    srv.request.hidden = {64, 64};
    expect_refused(
        srv, "hidden 64,64 contradicts init_checkpoint " + path + ", a critic of hidden 32,32");
  }
  {
    auto srv = small_request("contradicts_activation.safetensors");
    srv.request.init_checkpoint = path;
    srv.request.activation = "tanh";
    expect_refused(srv, "activation tanh contradicts init_checkpoint " + path + ", a relu critic");
  }
  {
    auto srv = small_request("not_a_critic.safetensors");
    srv.request.init_checkpoint = small_bag_;
    expect_refused(srv, "init_checkpoint: ");
  }
  // The checkpoint's own architecture, given or left empty, is accepted.
  for (const std::vector<std::uint32_t>& hidden :
       {std::vector<std::uint32_t>{32, 32}, std::vector<std::uint32_t>{}}) {
    auto srv = small_request("from_init.safetensors");
    srv.request.init_checkpoint = path;
    srv.request.hidden = hidden;
    srv.request.activation = hidden.empty() ? "" : "relu";
    ASSERT_TRUE(ros::service::call(kService, srv));
    EXPECT_TRUE(srv.response.success) << srv.response.message;
  }
}

TEST_F(PretrainNodeTest, NamespacedAndTruncatedBagsAreRead) {
  // On another topic than /transition (rosbag record in ns collect writes `transition`), then cut
  // short: the bag library reads what it can, and the response carries its warning.
  const std::string full = dir_ + "/namespaced.bag";
  write_bag(full, collect("cartpole_swingup", 1, 400, 6), "/collect/transition");
  ntk_sac::PretrainCritic srv = small_request("namespaced.safetensors");
  srv.request.bags = {full};
  ASSERT_TRUE(ros::service::call(kService, srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_NE(srv.response.message.find("on 399 pairs"), std::string::npos) << srv.response.message;
  EXPECT_EQ(srv.response.message.find("warning"), std::string::npos) << srv.response.message;

  const std::string cut = dir_ + "/namespaced_cut.bag";
  truncate_copy(full, cut, fs::file_size(full) * 6 / 10);
  ntk_sac::PretrainCritic part = small_request("namespaced_cut.safetensors");
  part.request.bags = {cut};
  ASSERT_TRUE(ros::service::call(kService, part));
  ASSERT_TRUE(part.response.success) << part.response.message;
  EXPECT_NE(part.response.message.find("warning: " + cut + ": not readable by rosbag"),
            std::string::npos)
      << part.response.message;
  EXPECT_TRUE(fs::is_regular_file(part.response.checkpoint));
}

TEST_F(PretrainNodeTest, BufferedTransitions) {
  // As `rosbag play experience.bag` would: ntk_sac/Transition messages on `transition`.
  ros::Publisher pub = nh_.advertise<ntk_sac::Transition>("/transition", 1000);
  ASSERT_TRUE(ntk_sac::test::wait_subscribers(pub, 1, 10.0));
  const auto ts = collect("cartpole_swingup", 1, 300, 5);
  for (const auto& t : ts) {
    pub.publish(ntk_sac::bag::to_message(t, ros::Time(0), 0));
    ros::WallDuration(0.0005).sleep();
  }
  ros::WallDuration(1.0).sleep();
  ntk_sac::PretrainCritic srv = small_request("buffered.safetensors");
  srv.request.bags.clear();
  ASSERT_TRUE(ros::service::call(kService, srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_NE(srv.response.message.find("on 299 pairs"), std::string::npos) << srv.response.message;
  ASSERT_TRUE(fs::is_regular_file(srv.response.checkpoint));

  // The same transitions as a bag give the same metrics (what `ntk_sac ntk` on that bag reports).
  const std::string bag = dir_ + "/buffered.bag";
  write_bag(bag, ts);
  const ntk_sac::pretrain::Experience e = ntk_sac::bag::read_experience({bag});
  const auto x = ntk_sac::pretrain::gather_rows<double>(e.state_action,
                                                        ntk_sac::pretrain::probe_indices(e, 16, 0));
  auto critic = ntk_sac::pretrain::load_critic<double>(srv.response.checkpoint);
  expect_metrics(srv.response.after,
                 ntk_sac::pretrain::ntk_metrics(ntk_sac::pretrain::ntk(critic.q[0], x)));

  // A request of another task than the buffered experience is refused.
  ntk_sac::PretrainCritic other = small_request("buffered_other.safetensors");
  other.request.bags.clear();
  other.request.task = "walker_walk";
  expect_refused(other, "of task cartpole_swingup, not walker_walk");
}

}  // namespace

int main(int argc, char** argv) {
  return ntk_sac::test::run_graph_tests(argc, argv, "pretrain_node_test", 2);
}

TEST_F(PretrainNodeTest, PixelBagsPretrainAPixelCriticAndRefuseAStateOne) {
  // One cartpole episode at PlaNet's action repeat with 12x12 frames, and a small pixel critic of
  // that size (the node's default is SAC-AE's 84x84 critic).
  namespace pt = ntk_sac::pretrain;
  const std::string pixel_bag = dir_ + "/pixels.bag";
  {
    ntk_sac::bag::TransitionBagWriter w(pixel_bag);
    pt::CollectOptions o;
    o.task = "cartpole_swingup";
    o.episodes = 1;
    o.action_repeat = pt::pixel_action_repeat(o.task);
    pt::collect_random_pixels(
        o, 12, [&](const pt::Transition& t) { w.write(t); },
        [&](const pt::Frame& f) { w.write(f); });
    w.close();
  }
  pt::PixelCriticSpec spec;
  spec.action_dim = 1;
  spec.image_size = 12;
  spec.filters = 4;
  spec.strides = {2, 1};
  spec.feature_dim = 8;
  spec.hidden = {16};
  const std::string pixel_init = dir_ + "/pixel_init.safetensors";
  pt::save_pixel_critic(pixel_init, *pt::make_pixel_critic<float>(spec, 1));
  ntk_sac::PretrainCritic srv = small_request("pixel/critic.safetensors");
  srv.request.bags = {pixel_bag};
  srv.request.hidden.clear();
  srv.request.init_checkpoint = pixel_init;
  srv.request.epochs = 1;
  srv.request.lr = 1e-10;  // 1e-6 blows a pixel critic's kernel up: diverged
  ASSERT_TRUE(ros::service::call(kService, srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_EQ(srv.response.pairs, 124u);
  EXPECT_TRUE(pt::is_pixel_critic_file(srv.response.checkpoint));
  EXPECT_EQ(pt::load_pixel_critic<float>(srv.response.checkpoint)->metadata.at("pretrain.a"),
            "1");  // the paper's pixel setting, not the test preset's a = 2.5
  EXPECT_EQ(srv.response.before.n, 16u);
  ASSERT_TRUE(progress_.wait_any(5.0, 0));
  ros::WallDuration(0.5).sleep();  // the last progress messages
  {
    auto state = small_request("state_on_pixels.safetensors");
    state.request.bags = {pixel_bag};
    const std::string state_init = dir_ + "/state_init.safetensors";
    pt::CriticSpec cs;
    cs.obs_dim = 5;
    cs.action_dim = 1;
    cs.hidden = {32, 32};
    pt::save_critic(state_init, pt::make_critic<double>(cs, 1));
    state.request.init_checkpoint = state_init;
    expect_refused(state, "init_checkpoint: " + state_init +
                              ": not a pixel critic (a state critic of obs_dim 5)");
  }
  {
    auto pixel = small_request("pixel_on_states.safetensors");
    pixel.request.hidden.clear();
    pixel.request.init_checkpoint = pixel_init;
    expect_refused(pixel, "init_checkpoint " + pixel_init +
                              " is a pixel critic, the experience has states only");
  }
}
