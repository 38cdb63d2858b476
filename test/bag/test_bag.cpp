// Experience bags: round trip, several bags, caps, and every bad bag named in the error.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <std_msgs/String.h>
#include <sys/stat.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "common/errors.h"
#include "common/scratch_dir.h"
#include "ntk_sac/bag/transition_bag.h"

namespace ntk_sac::bag {
namespace {
using test::error_of;

namespace fs = std::filesystem;

using BagTest = test::ScratchDirTest;

pretrain::Transition make(const std::string& task, std::uint32_t ep, std::uint32_t step,
                          int obs = 3, int act = 2) {
  pretrain::Transition t;
  t.task = task;
  t.episode = ep;
  t.step = step;
  for (int i = 0; i < obs; ++i) t.observation.push_back(float(ep * 1000 + step) + 0.1f * i);
  for (int i = 0; i < act; ++i) t.action.push_back(0.01f * float(step) - 0.5f * i);
  t.reward = 0.5 * step;
  t.next_observation = t.observation;
  for (auto& v : t.next_observation) v += 1;
  t.truncated = step == 19;
  return t;
}

std::vector<pretrain::Transition> episodes(const std::string& task, int n, int steps = 20,
                                           int obs = 3, int act = 2) {
  std::vector<pretrain::Transition> ts;
  for (int e = 0; e < n; ++e)
    for (int s = 0; s < steps; ++s)
      ts.push_back(make(task, std::uint32_t(e), std::uint32_t(s), obs, act));
  return ts;
}

void write(const std::string& path, const std::vector<pretrain::Transition>& ts,
           std::uint32_t chunk = 768 * 1024) {
  TransitionBagWriter w(path, kDefaultTopic, 0.01, chunk);
  for (const auto& t : ts) w.write(t);
  w.close();
}

std::string bytes_of(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
void write_bytes(const std::string& file, const std::string& bytes) {
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
}
std::string u32_bytes(std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }
std::string float_bytes(float v) { return std::string(reinterpret_cast<const char*>(&v), 4); }
// A bag record field "name=value" with its length.
std::string field(const std::string& name, const std::string& value) {
  return u32_bytes(std::uint32_t(name.size() + 1 + value.size())) + name + "=" + value;
}
// A bag v2.0 file header record whose index_pos is 0 (a bag that was never closed).
std::string unindexed_bag_start() {
  const std::string fields = field("op", "\x03") + field("index_pos", std::string(8, '\0')) +
                             field("conn_count", u32_bytes(0)) + field("chunk_count", u32_bytes(0));
  return "#ROSBAG V2.0\n" + u32_bytes(std::uint32_t(fields.size())) + fields + u32_bytes(0);
}

TEST_F(BagTest, RoundTripAndPairs) {
  const auto ts = episodes("toy", 3);
  write(path("a.bag"), ts);
  EXPECT_TRUE(fs::exists(path("a.bag")));
  EXPECT_FALSE(fs::exists(path("a.bag.active")));
  const auto r = read_transitions({path("a.bag")});
  EXPECT_TRUE(r.warnings.empty());
  ASSERT_EQ(r.transitions.size(), ts.size());
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const auto& a = ts[i];
    const auto& b = r.transitions[i];
    EXPECT_EQ(a.task, b.task);
    EXPECT_EQ(a.episode, b.episode);
    EXPECT_EQ(a.step, b.step);
    EXPECT_EQ(a.observation, b.observation);
    EXPECT_EQ(a.action, b.action);
    EXPECT_EQ(a.reward, b.reward);
    EXPECT_EQ(a.next_observation, b.next_observation);
    EXPECT_EQ(a.terminal, b.terminal);
    EXPECT_EQ(a.truncated, b.truncated);
  }
  std::vector<std::string> warnings;
  const auto e = read_experience({path("a.bag")}, {}, &warnings);
  EXPECT_EQ(e.num_pairs(), 3 * 19);
  EXPECT_EQ(e.obs_dim, 3);
  EXPECT_EQ(e.action_dim, 2);
  // next_observation (obs + 1) is the successor's observation: the only warning is the task's.
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_CONTAINS(warnings[0], "task 'toy' is not a task of this build");
  auto broken = ts;
  broken[3].next_observation[0] += 5;
  write(path("b.bag"), broken);
  warnings.clear();
  read_experience({path("b.bag")}, {}, &warnings);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_CONTAINS(warnings[0], "1 successors have an observation that differs");
}

TEST_F(BagTest, SeveralBagsKeepTheirEpisodesApartAndCapsCount) {
  write(path("a.bag"), episodes("toy", 2));
  write(path("b.bag"), episodes("toy", 2));  // the same episode numbers again
  const auto e = read_experience({path("a.bag"), path("b.bag")});
  EXPECT_EQ(e.num_transitions(), 80);
  EXPECT_EQ(e.num_pairs(), 4 * 19);
  ReadOptions cap;
  cap.max_transitions = 50;
  const auto r = read_transitions({path("a.bag"), path("b.bag")}, cap);
  ASSERT_EQ(r.transitions.size(), 50u);
  EXPECT_EQ(r.transitions[45].source, 1u);
  ReadOptions other_topic;
  other_topic.topic = "/elsewhere";
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({path("a.bag")}, other_topic); }),
                  "no messages on topic /elsewhere (topics: /transition (ntk_sac/Transition))");
}

TEST_F(BagTest, AnyTopicReadsEveryTransitionTopic) {
  // As `rosbag record` writes a namespaced topic: an empty topic takes every ntk_sac/Transition.
  {
    TransitionBagWriter w(path("ns.bag"), "/collect/transition");
    for (const auto& t : episodes("toy", 2)) w.write(t);
    w.close();
  }
  ReadOptions any;
  any.topic = "";
  EXPECT_EQ(read_transitions({path("ns.bag")}, any).transitions.size(), 40u);
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({path("ns.bag")}); }),
                  "no messages on topic /transition (topics: /collect/transition");
  // Unindexed, too.
  const auto size = fs::file_size(path("ns.bag"));
  std::vector<char> bytes(size);
  std::ifstream(path("ns.bag"), std::ios::binary).read(bytes.data(), std::streamsize(size));
  std::ofstream(path("cut.bag"), std::ios::binary).write(bytes.data(), std::streamsize(size - 50));
  const auto cut = read_transitions({path("cut.bag")}, any);
  EXPECT_GT(cut.transitions.size(), 0u);
  EXPECT_EQ(cut.warnings.size(), 1u);
  // A bag without any transition names what it holds.
  {
    rosbag::Bag b(path("s.bag"), rosbag::bagmode::Write);
    std_msgs::String s;
    s.data = "hello";
    b.write("/chatter", ros::Time(1), s);
  }
  const auto err = error_of<BagError>([&] { read_transitions({path("s.bag")}, any); });
  EXPECT_CONTAINS(err, path("s.bag") + ": no ntk_sac/Transition messages on any topic");
  EXPECT_CONTAINS(err, "/chatter (std_msgs/String)");
}

TEST_F(BagTest, WrongMessageType) {
  {
    rosbag::Bag b(path("s.bag"), rosbag::bagmode::Write);
    std_msgs::String s;
    s.data = "hello";
    b.write("/transition", ros::Time(1), s);
  }
  const auto err = error_of<BagError>([&] { read_transitions({path("s.bag")}); });
  EXPECT_CONTAINS(err, path("s.bag"));
  EXPECT_CONTAINS(err, "carries std_msgs/String, expected ntk_sac/Transition");
}

TEST_F(BagTest, AnotherTask) {
  write(path("a.bag"), episodes("toy", 1));
  write(path("b.bag"), episodes("other_toy", 1));
  auto err = error_of<BagError>([&] { read_transitions({path("a.bag"), path("b.bag")}); });
  EXPECT_CONTAINS(err, path("b.bag"));
  EXPECT_CONTAINS(err, "is of task 'other_toy', expected 'toy'");
  ReadOptions want;
  want.task = "cartpole_swingup";
  err = error_of<BagError>([&] { read_transitions({path("a.bag")}, want); });
  EXPECT_CONTAINS(err, path("a.bag"));
  EXPECT_CONTAINS(err, "expected 'cartpole_swingup' (as requested)");
}

TEST_F(BagTest, InconsistentDimensions) {
  auto ts = episodes("toy", 1);
  ts[5].observation.push_back(0);
  write(path("a.bag"), ts);
  const auto err = error_of<BagError>([&] { read_transitions({path("a.bag")}); });
  EXPECT_CONTAINS(err, path("a.bag") + ": message 5 has inconsistent dimensions");
  // Across bags, too.
  write(path("b.bag"), episodes("toy", 1));
  write(path("c.bag"), episodes("toy", 1, 20, 4, 2));
  EXPECT_CONTAINS(error_of<BagError>([&] {
                    read_transitions({path("b.bag"), path("c.bag")});
                  }),
                  path("c.bag") + ": message 0 has inconsistent dimensions");
  // A known task's dimensions are checked against the task (cartpole: obs 5, action 1).
  write(path("d.bag"), episodes("cartpole_swingup", 1, 20, 3, 1));
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({path("d.bag")}); }),
                  "but task cartpole_swingup has obs 5 and action 1");
}

TEST_F(BagTest, TruncatedBagIsReadUpToTheDamage) {
  const auto ts = episodes("toy", 20);  // 400 transitions in ~2 KB chunks
  write(path("full.bag"), ts, 2048);
  const auto size = fs::file_size(path("full.bag"));
  std::vector<char> bytes(size);
  std::ifstream(path("full.bag"), std::ios::binary).read(bytes.data(), std::streamsize(size));
  std::ofstream(path("cut.bag"), std::ios::binary)
      .write(bytes.data(), std::streamsize(size * 6 / 10));
  const auto r = read_transitions({path("cut.bag")});
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_CONTAINS(r.warnings[0], path("cut.bag"));
  EXPECT_CONTAINS(r.warnings[0], "recovered");
  EXPECT_GT(r.transitions.size(), 100u);
  EXPECT_LT(r.transitions.size(), 400u);
  for (std::size_t i = 0; i < r.transitions.size(); ++i) {
    EXPECT_EQ(r.transitions[i].observation, ts[i].observation) << i;
    EXPECT_EQ(r.transitions[i].action, ts[i].action) << i;
  }
  // Cut inside the file header: nothing to recover.
  std::ofstream(path("stub.bag"), std::ios::binary).write(bytes.data(), 100);
  const auto err = error_of<BagError>([&] { read_transitions({path("stub.bag")}); });
  EXPECT_CONTAINS(err, path("stub.bag"));
  EXPECT_CONTAINS(err, "no transitions on /transition could be recovered");
}

TEST_F(BagTest, UnclosedBagIsRecoveredWhole) {
  // A bag whose writer died has index_pos 0 in its header: rosbag refuses it unindexed.
  const auto ts = episodes("toy", 5);
  write(path("full.bag"), ts, 2048);
  std::fstream f(path("full.bag"), std::ios::in | std::ios::out | std::ios::binary);
  std::vector<char> head(4096);
  f.read(head.data(), 4096);
  const std::string h(head.data(), head.size());
  const auto at = h.find("index_pos=");
  ASSERT_NE(at, std::string::npos);
  f.seekp(std::streamoff(at + 10));
  const char zeros[8] = {};
  f.write(zeros, 8);
  f.close();
  const auto r = read_transitions({path("full.bag")});
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_CONTAINS(r.warnings[0], "recovered 100 transitions");
  EXPECT_EQ(r.transitions.size(), ts.size());
}

TEST_F(BagTest, NotABagMissingFileAndUnwritablePath) {
  std::ofstream(path("text.bag")) << "just text, long enough to not be a header of any kind\n";
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({path("text.bag")}); }),
                  path("text.bag") + ": not a rosbag v2.0 file");
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({path("none.bag")}); }),
                  path("none.bag") + ": no such bag file");
  EXPECT_CONTAINS(error_of<BagError>([&] { TransitionBagWriter w(path("no/such/dir/x.bag")); }),
                  "cannot write " + path("no/such/dir/x.bag"));
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({}); }), "no bag given");
}

TEST_F(BagTest, NestedChunksAreRefusedWithoutRecursion) {
  // 100000 chunk records, each inside the previous one's data: the scanner must not recurse.
  const int depth = 100000;
  const std::string head_fields = field("op", "\x05") + field("compression", "none");
  const std::size_t record = 4 + head_fields.size() + 9 + 4 + 4;  // + size field, data length
  std::string b = unindexed_bag_start();
  for (int i = 0; i < depth; ++i) {
    const auto inside = std::uint32_t(std::size_t(depth - 1 - i) * record);
    const std::string fields = head_fields + field("size", u32_bytes(inside));
    b += u32_bytes(std::uint32_t(fields.size())) + fields + u32_bytes(inside);
  }
  write_bytes(path("nested.bag"), b);
  const auto err = error_of<BagError>([&] { read_transitions({path("nested.bag")}); });
  EXPECT_CONTAINS(err, path("nested.bag"));
  EXPECT_CONTAINS(err, "a chunk inside a chunk");
}

TEST_F(BagTest, LengthFieldsAreBoundedByTheMessage) {
  write(path("a.bag"), episodes("toy", 2));
  const std::string good = bytes_of(path("a.bag"));
  // The action of step s of episode 0 is 0.01 s - 0.5 i: its length field precedes it.
  auto action_of_step = [&](int step) {
    const float a0 = 0.01f * float(step) - 0.5f * 0, a1 = 0.01f * float(step) - 0.5f * 1;
    const auto at = good.find(u32_bytes(2) + float_bytes(a0) + float_bytes(a1));
    EXPECT_NE(at, std::string::npos);
    return at;
  };
  std::string b = good;
  b.replace(action_of_step(5), 4, u32_bytes((1u << 30) + 1));
  write_bytes(path("later.bag"), b);
  const auto r = read_transitions({path("later.bag")});
  EXPECT_EQ(r.transitions.size(), 5u);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_CONTAINS(r.warnings[0], "action of 1073741825 values");
  b = good;
  b.replace(action_of_step(0), 4, u32_bytes((1u << 30) + 1));
  write_bytes(path("first.bag"), b);
  const auto err = error_of<BagError>([&] { read_transitions({path("first.bag")}); });
  EXPECT_CONTAINS(err, path("first.bag") + ": no transition could be read");
  EXPECT_CONTAINS(err, "action of 1073741825 values");
}

TEST_F(BagTest, DamagedIndexNeverCrashes) {
  write(path("a.bag"), episodes("toy", 2, 4), 300);  // several chunks, each with its index
  const std::string good = bytes_of(path("a.bag"));
  auto read_or_refuse = [&](const std::string& bytes, const std::string& what) {
    write_bytes(path("bad.bag"), bytes);
    try {
      read_transitions({path("bad.bag")});
    } catch (const BagError&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": " << e.what();
    }
  };
  const auto index_pos = good.rfind(field("op", "\x07"));  // the index: connections, chunk infos
  ASSERT_NE(index_pos, std::string::npos);
  std::string junk = good;
  for (std::size_t i = index_pos; i < std::min(junk.size(), index_pos + 200); ++i)
    junk[i] = char(0xA5 ^ i);
  read_or_refuse(junk, "200 junk bytes in the index");
  // Flipped bytes: every byte of the index, of each chunk's index records, and every 29th byte
  // elsewhere (each read opens rosbag, whose plugin loading costs ~15 ms).
  // The message definition's text (most of the index) is only skimmed.
  const auto definition = good.find("message_definition=", index_pos);
  const auto after_definition = good.find("type=", definition);
  ASSERT_NE(after_definition, std::string::npos);
  std::set<std::size_t> where;
  for (std::size_t i = index_pos; i < good.size(); ++i)
    if (i < definition + 32 || i + 8 > after_definition || i % 29 == 0) where.insert(i);
  for (std::size_t i = 13; i < good.size(); i += 29) where.insert(i);
  const std::string index_op = field("op", "\x04");
  for (auto at = good.find(index_op); at != std::string::npos; at = good.find(index_op, at + 1))
    for (std::size_t i = at - 4; i < std::min(good.size(), at + 64); ++i) where.insert(i);
  for (std::size_t i : where) {
    std::string b = good;
    b[i] = char(b[i] ^ 0xFF);
    read_or_refuse(b, "byte " + std::to_string(i) + " flipped");
  }
  EXPECT_GT(where.size(), 200u);
}

TEST_F(BagTest, CompressedBagsAreReadThroughTheirIndex) {
  // Their connection records are inside compressed chunks: the structure check cannot see them
  // there, only in the index.
  const auto ts = episodes("toy", 3);
  for (const auto compression : {rosbag::compression::LZ4, rosbag::compression::BZ2}) {
    {
      rosbag::Bag b;
      b.open(path("c.bag"), rosbag::bagmode::Write);
      b.setCompression(compression);
      b.setChunkThreshold(1024);
      for (std::size_t i = 0; i < ts.size(); ++i) {
        const ros::Time stamp(1.0 + 0.01 * double(i));
        b.write(kDefaultTopic, stamp, to_message(ts[i], stamp, std::uint32_t(i)));
      }
    }
    const auto r = read_transitions({path("c.bag")});
    EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
    ASSERT_EQ(r.transitions.size(), ts.size());
    EXPECT_EQ(r.transitions.back().observation, ts.back().observation);
  }
}

TEST_F(BagTest, NonFiniteRewardsAndNextObservationsAreRefused) {
  auto ts = episodes("toy", 1);
  ts[4].reward = std::numeric_limits<double>::quiet_NaN();
  write(path("reward.bag"), ts);
  auto err = error_of<BagError>([&] { read_transitions({path("reward.bag")}); });
  EXPECT_CONTAINS(err, "message 4 has a non-finite reward");
  ts = episodes("toy", 1);
  ts[7].next_observation[1] = std::numeric_limits<float>::infinity();
  write(path("next.bag"), ts);
  err = error_of<BagError>([&] { read_transitions({path("next.bag")}); });
  EXPECT_CONTAINS(err, "message 7 has a non-finite next_observation");
}

TEST_F(BagTest, TaskNamesAreNamesNeverPaths) {
  write(path("empty.bag"), episodes("", 1));
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({path("empty.bag")}); }),
                  "has no task name");
  write(path("path.bag"), episodes("../../etc/passwd", 1));
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({path("path.bag")}); }),
                  "task '../../etc/passwd', which is not a task name");
  write(path("unknown.bag"), episodes("foo_bar", 1));
  std::vector<std::string> warnings;
  const auto e = read_experience({path("unknown.bag")}, {}, &warnings);
  EXPECT_EQ(e.task, "foo_bar");
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_CONTAINS(warnings[0], "task 'foo_bar' is not a task of this build");
}

TEST_F(BagTest, FifoIsRefusedNotOpened) {
  ASSERT_EQ(::mkfifo(path("fifo.bag").c_str(), 0600), 0);
  EXPECT_CONTAINS(error_of<BagError>([&] { read_transitions({path("fifo.bag")}); }),
                  path("fifo.bag") + ": not a regular file");
}

}  // namespace
}  // namespace ntk_sac::bag
