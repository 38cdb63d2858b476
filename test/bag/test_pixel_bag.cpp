// Pixel bags: transitions with their frames round-trip, stacks are built at reading, and frames
// of a wrong size or missing are refused naming the bag and the message.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/errors.h"
#include "common/scratch_dir.h"
#include "ntk_sac/Frame.h"
#include "ntk_sac/bag/transition_bag.h"

namespace ntk_sac::bag {
namespace {
using test::error_of;

namespace fs = std::filesystem;

using PixelBagTest = test::ScratchDirTest;

constexpr int kSize = 6;

// Frame (e, s): every byte tells its episode, step, pixel and channel apart.
pretrain::Frame frame(std::uint32_t e, std::uint32_t s, int size = kSize) {
  pretrain::Frame f;
  f.task = "cartpole_swingup";
  f.episode = e;
  f.step = s;
  f.width = f.height = size;
  for (int p = 0; p < size * size; ++p)
    for (int c = 0; c < 3; ++c) f.rgb.push_back(std::uint8_t((e * 50 + s * 7 + p * 3 + c) % 256));
  return f;
}

pretrain::Transition transition(std::uint32_t e, std::uint32_t s) {
  pretrain::Transition t;
  t.task = "cartpole_swingup";
  t.episode = e;
  t.step = s;
  t.observation.assign(5, float(s));
  t.next_observation.assign(5, float(s + 1));
  t.action = {0.1f * float(s)};
  t.reward = 1;
  return t;
}

// Episodes of `steps` transitions, written as collect --pixels does: frame 0 after the reset,
// frame k + 1 after transition k. `change` may alter a frame before it is written.
template <typename Change>
void write_pixel_bag(const std::string& file, int episodes, int steps, Change change,
                     bool lz4 = false) {
  TransitionBagWriter w(file, kDefaultTopic, 0.01, 768 * 1024, lz4);
  for (int e = 0; e < episodes; ++e) {
    auto f0 = frame(std::uint32_t(e), 0);
    change(f0);
    w.write(f0);
    for (int s = 0; s < steps; ++s) {
      w.write(transition(std::uint32_t(e), std::uint32_t(s)));
      auto f = frame(std::uint32_t(e), std::uint32_t(s + 1));
      change(f);
      w.write(f);
    }
  }
  w.close();
}
void write_pixel_bag(const std::string& file, int episodes, int steps) {
  write_pixel_bag(file, episodes, steps, [](pretrain::Frame&) {});
}

TEST_F(PixelBagTest, TransitionsAndFramesRoundTripAsStacks) {
  write_pixel_bag(path("p.bag"), 2, 4);
  EXPECT_TRUE(has_frames(path("p.bag")));
  const auto e = read_pixel_experience({path("p.bag")}, {}, 3, kSize);
  EXPECT_EQ(e.states.num_transitions(), 8);
  EXPECT_EQ(e.states.num_pairs(), 2 * 3);
  EXPECT_EQ(e.num_frames(), 2 * 5);  // each frame once, the last of an episode included
  ASSERT_EQ(e.observation_size(), 3 * 3 * kSize * kSize);
  std::vector<float> obs(std::size_t(e.observation_size()));
  const int plane = kSize * kSize;
  for (std::int64_t r = 0; r < e.states.num_transitions(); ++r) {
    const std::uint32_t ep = std::uint32_t(r / 4), step = std::uint32_t(r % 4);
    e.observation(r, obs.data());
    for (int k = 0; k < 3; ++k) {  // oldest first; before the start: the episode's first frame
      const int back = 2 - k;
      const auto want = frame(ep, step >= std::uint32_t(back) ? step - std::uint32_t(back) : 0);
      for (int p = 0; p < plane; ++p)
        for (int c = 0; c < 3; ++c)  // channels first
          ASSERT_EQ(obs[std::size_t((k * 3 + c) * plane + p)],
                    float(want.rgb[std::size_t(p * 3 + c)]) / 255.f)
              << "row " << r << " stack slot " << k << " pixel " << p << " channel " << c;
    }
  }
  // The transitions are those of a state bag: the same bag pretrains a state critic.
  EXPECT_EQ(read_experience({path("p.bag")}).num_pairs(), 6);
  // LZ4-compressed chunks (collect --lz4) read the same.
  write_pixel_bag(
      path("lz4.bag"), 2, 4, [](pretrain::Frame&) {}, true);
  const auto z = read_pixel_experience({path("lz4.bag")}, {}, 3, kSize);
  EXPECT_EQ(z.pixels, e.pixels);
  EXPECT_EQ(z.stacks, e.stacks);
  EXPECT_EQ(z.states.state_action, e.states.state_action);
  EXPECT_LT(fs::file_size(path("lz4.bag")), fs::file_size(path("p.bag")));
}

TEST_F(PixelBagTest, StateBagIsNotAPixelBag) {
  {
    TransitionBagWriter w(path("s.bag"));
    for (std::uint32_t s = 0; s < 3; ++s) w.write(transition(0, s));
    w.close();
  }
  EXPECT_FALSE(has_frames(path("s.bag")));
  const auto err =
      error_of<BagError>([&] { read_pixel_experience({path("s.bag")}, {}, 3, kSize); });
  EXPECT_CONTAINS(err, path("s.bag"));
  EXPECT_CONTAINS(err, "not a pixel bag");
}

TEST_F(PixelBagTest, AnythingButABagHasNoFrames) {
  std::ofstream(path("junk.bag")) << std::string(300, 'x');
  std::ofstream(path("short.bag")) << "#ROS";
  EXPECT_FALSE(has_frames(path("junk.bag")));
  EXPECT_FALSE(has_frames(path("short.bag")));
  EXPECT_FALSE(has_frames(path("missing.bag")));
  EXPECT_FALSE(has_frames(dir_.string()));  // a directory
}

TEST_F(PixelBagTest, WrongFrameSizeNamesBagAndMessage) {
  write_pixel_bag(path("big.bag"), 1, 3, [](pretrain::Frame& f) {
    if (f.step == 2) f = frame(f.episode, f.step, kSize + 1);
  });
  const auto err =
      error_of<BagError>([&] { read_pixel_experience({path("big.bag")}, {}, 3, kSize); });
  EXPECT_CONTAINS(err,
                  path("big.bag") + ": frame message 2 (episode 0, step 2) is 7x7, expected 6x6");
  // A short data block behind a right size.
  write_pixel_bag(path("short.bag"), 1, 3, [](pretrain::Frame& f) {
    if (f.step == 1) f.rgb.pop_back();
  });
  const auto err2 =
      error_of<BagError>([&] { read_pixel_experience({path("short.bag")}, {}, 3, kSize); });
  EXPECT_CONTAINS(err2, path("short.bag") + ": frame message 1 (episode 0, step 1) has a row step");
  // The critic's size is what counts: the same bag read for 8x8 frames.
  write_pixel_bag(path("ok.bag"), 1, 3);
  EXPECT_CONTAINS(error_of<BagError>([&] { read_pixel_experience({path("ok.bag")}, {}, 3, 8); }),
                  "is 6x6, expected 8x8");
}

TEST_F(PixelBagTest, FramesOfAnotherMessageDefinitionAreRefused) {
  // The bag's frame connections say another ntk_sac/Frame (an older build's): same name, another
  // md5sum. Its bytes must not be read as this build's layout.
  write_pixel_bag(path("ok.bag"), 1, 3);
  std::stringstream bytes;
  bytes << std::ifstream(path("ok.bag"), std::ios::binary).rdbuf();
  std::string file = bytes.str();
  const std::string md5 = ros::message_traits::MD5Sum<ntk_sac::Frame>::value();
  int replaced = 0;
  for (auto at = file.find(md5); at != std::string::npos; at = file.find(md5, at), ++replaced)
    file.replace(at, md5.size(), std::string(md5.size(), '0'));
  ASSERT_GT(replaced, 0);
  std::ofstream(path("other.bag"), std::ios::binary) << file;
  const auto err =
      error_of<BagError>([&] { read_pixel_experience({path("other.bag")}, {}, 3, kSize); });
  EXPECT_CONTAINS(err, path("other.bag") + ": topic ");
  EXPECT_CONTAINS(err, "carries another definition of ntk_sac/Frame (md5sum " +
                           std::string(32, '0') + ", this build's is " + md5 + ")");
}

TEST_F(PixelBagTest, MissingFrameNamesTheTransition) {
  TransitionBagWriter w(path("gap.bag"));
  w.write(frame(0, 0));
  for (std::uint32_t s = 0; s < 4; ++s) {
    w.write(transition(0, s));
    if (s != 1) w.write(frame(0, s + 1));  // frame 2 never written
  }
  w.close();
  const auto err =
      error_of<BagError>([&] { read_pixel_experience({path("gap.bag")}, {}, 3, kSize); });
  EXPECT_CONTAINS(err, path("gap.bag"));
  EXPECT_CONTAINS(err, "transition 2 (episode 0, step 2) has no frame of step 2");
}

TEST_F(PixelBagTest, FramesOfAnotherTaskAreRefused) {
  write_pixel_bag(path("mixed.bag"), 1, 3, [](pretrain::Frame& f) {
    if (f.step == 2) f.task = "cheetah_run";
  });
  EXPECT_CONTAINS(
      error_of<BagError>([&] { read_pixel_experience({path("mixed.bag")}, {}, 3, kSize); }),
      path("mixed.bag") + ": frame message 2 (episode 0, step 2) is of task " +
          "'cheetah_run', the transitions of 'cartpole_swingup'");
}

TEST_F(PixelBagTest, MaxTransitionsReadsTheFirstOnesWithTheirFrames) {
  write_pixel_bag(path("p.bag"), 2, 4);
  ReadOptions first_five;
  first_five.max_transitions = 5;
  const auto e = read_pixel_experience({path("p.bag")}, first_five, 3, kSize);
  EXPECT_EQ(e.states.num_transitions(), 5);
  std::vector<float> obs(std::size_t(e.observation_size()));
  e.observation(4, obs.data());  // episode 1, step 0: its stack is three of frame (1, 0)
  EXPECT_EQ(obs[0], float(frame(1, 0).rgb[0]) / 255.f);
}

TEST_F(PixelBagTest, AnUnindexedPixelBagIsRefusedWithTheRepair) {
  // Cut before its index (a recorder killed): transitions could be recovered, frames are not.
  {
    TransitionBagWriter w(path("p.bag"), kDefaultTopic, 0.01, 256);  // small chunks
    for (std::uint32_t s = 0; s < 8; ++s) {
      w.write(frame(0, s));
      w.write(transition(0, s));
    }
    w.close();
  }
  std::stringstream bytes;
  bytes << std::ifstream(path("p.bag"), std::ios::binary).rdbuf();
  std::ofstream(path("cut.bag"), std::ios::binary) << bytes.str().substr(0, bytes.str().size() / 2);
  EXPECT_EQ(read_transitions({path("cut.bag")}).warnings.size(), 1u);
  const auto err =
      error_of<BagError>([&] { read_pixel_experience({path("cut.bag")}, {}, 3, kSize); });
  EXPECT_CONTAINS(err, path("cut.bag") + ": its frames need a bag rosbag can read (");
  EXPECT_CONTAINS(err, "`rosbag reindex` can repair the file");
}

}  // namespace
}  // namespace ntk_sac::bag
