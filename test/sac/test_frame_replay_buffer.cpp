// The pixel replay buffer: frame stacks at episode starts, wrap-around, sampling, bad use.
#include <gtest/gtest.h>

#include <set>
#include <vector>

#include "ntk_sac/sac/frame_replay_buffer.h"
#include "ntk_sac/support/allocation_counter.h"

namespace ntk_sac::sac {
namespace {

constexpr nn::ImageShape kFrame{1, 2, 2};

// Frame n has every byte n (n < 256), its transition's action and reward are n too, so every
// sampled value tells which frame it came from.
std::vector<std::uint8_t> frame(int n) {
  return std::vector<std::uint8_t>(std::size_t(kFrame.size()), std::uint8_t(n));
}

// Frame numbers of a stack, from its first byte of each stacked frame.
std::vector<int> frames_of(const float* stack, int k) {
  std::vector<int> out;
  for (int j = 0; j < k; ++j) out.push_back(int(stack[j * kFrame.size()] * 255.f + 0.5f));
  return out;
}

// Episodes of `length` transitions, one after the other; returns each frame's episode start.
std::vector<int> fill(FrameReplayBuffer& buffer, int episodes, int length) {
  std::vector<int> start;
  int n = 0;
  for (int e = 0; e < episodes; ++e) {
    const int first = n;
    buffer.begin_episode(frame(n).data());
    start.push_back(first);
    for (int t = 0; t < length; ++t) {
      const float a = float(n);
      ++n;
      buffer.add(&a, a, 1.f, frame(n).data());
      start.push_back(first);
    }
    ++n;
  }
  return start;
}

TEST(FrameReplayBuffer, StacksRepeatTheFirstFrameOfTheEpisode) {
  FrameReplayBuffer buffer(kFrame, 3, 1, 50);
  fill(buffer, 2, 4);  // frames 0-4, then 5-9
  std::vector<float> stack(std::size_t(buffer.observation_size()));
  const std::vector<std::vector<int>> expected = {{0, 0, 0}, {0, 0, 1}, {0, 1, 2}, {1, 2, 3},
                                                  {2, 3, 4}, {5, 5, 5}, {5, 5, 6}, {5, 6, 7}};
  for (int f = 0; f < 8; ++f) {
    buffer.stack_at(f, stack.data());
    EXPECT_EQ(frames_of(stack.data(), 3), expected[std::size_t(f)]) << "frame " << f;
  }
  EXPECT_EQ(buffer.size(), 8);
}

TEST(FrameReplayBuffer, SamplesExactlyTheTransitionsWhoseFramesAreStillStored) {
  // 4 episodes of 5 transitions = 24 frames in a ring of 11: frames 13-23 remain.
  const int k = 3, capacity = 11;
  FrameReplayBuffer buffer(kFrame, k, 1, capacity);
  const std::vector<int> start = fill(buffer, 4, 5);
  const int total = int(start.size()), oldest = total - capacity;
  std::set<int> valid;  // transitions from f whose stacks (f and f + 1) are both stored
  for (int f = oldest; f + 1 < total; ++f)
    if (start[std::size_t(f + 1)] == start[std::size_t(f)] &&
        std::max(f - k + 1, start[std::size_t(f)]) >= oldest)
      valid.insert(f);
  EXPECT_EQ(buffer.size(), std::int64_t(valid.size()));

  Batch batch;
  batch.resize(500, buffer.observation_size(), 1);
  Rng rng(9);
  std::set<int> seen;
  for (int round = 0; round < 4; ++round) {
    buffer.sample(batch, rng);
    for (int i = 0; i < batch.size(); ++i) {
      const int f = int(batch.action(i, 0));
      ASSERT_TRUE(valid.count(f)) << "sampled the transition from frame " << f;
      EXPECT_EQ(batch.reward(i, 0), float(f));
      std::vector<int> obs, next;
      for (int j = 0; j < k; ++j) {
        obs.push_back(std::max(f - k + 1 + j, start[std::size_t(f)]));
        next.push_back(std::max(f - k + 2 + j, start[std::size_t(f)]));
      }
      EXPECT_EQ(frames_of(batch.obs.row(i).data(), k), obs);
      EXPECT_EQ(frames_of(batch.next_obs.row(i).data(), k), next);
      seen.insert(f);
    }
  }
  EXPECT_EQ(seen, valid);  // uniform over all of them: 2000 draws reach every one
}

TEST(FrameReplayBuffer, SamplingIsSeeded) {
  FrameReplayBuffer buffer(kFrame, 3, 1, 40);
  fill(buffer, 3, 10);
  Batch a, b;
  a.resize(64, buffer.observation_size(), 1);
  b.resize(64, buffer.observation_size(), 1);
  Rng r1(5), r2(5);
  buffer.sample(a, r1);
  buffer.sample(b, r2);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.action, b.action);
}

TEST(FrameReplayBuffer, StoresEachFrameOnce) {
  // 84 x 84 RGB stacked 3 deep, 6 actions. SAC-AE's buffer keeps two uint8 stacks of 3 frames per
  // transition (obs and next_obs); one frame per transition is a sixth of that.
  const int capacity = 1000;
  const double two_stacks = double(capacity) * 2 * 9 * 84 * 84;
  const std::size_t before = support::heap_bytes();
  FrameReplayBuffer buffer({3, 84, 84}, 3, 6, capacity);
  const double allocated = double(support::heap_bytes() - before);
  EXPECT_LT(allocated, two_stacks / 5);
  EXPECT_GE(allocated, double(capacity) * 3 * 84 * 84);  // every frame is kept
  EXPECT_EQ(buffer.observation_size(), 9 * 84 * 84);
}

// A wrapped buffer saved mid-episode and loaded into a fresh one samples the same batches and
// goes on the same way (a resumed run's replay); another capacity is refused.
TEST(FrameReplayBuffer, SavedAndLoadedIsTheSameBuffer) {
  FrameReplayBuffer buffer(kFrame, 3, 1, 25);
  fill(buffer, 4, 9);  // 40 frames: wrapped
  buffer.begin_episode(frame(200).data());
  const float a = 7;
  buffer.add(&a, 7, 1, frame(201).data());
  nn::SafeTensors st;
  buffer.save(st, "replay.");
  FrameReplayBuffer loaded(kFrame, 3, 1, 25);
  loaded.load(st, "replay.");
  EXPECT_EQ(loaded.size(), buffer.size());
  for (FrameReplayBuffer* b : {&buffer, &loaded}) b->add(&a, 8, 1, frame(202).data());
  Batch x, y;
  x.resize(64, buffer.observation_size(), 1);
  y.resize(64, buffer.observation_size(), 1);
  Rng r1(3), r2(3);
  buffer.sample(x, r1);
  loaded.sample(y, r2);
  EXPECT_EQ(x.obs, y.obs);
  EXPECT_EQ(x.next_obs, y.next_obs);
  EXPECT_EQ(x.action, y.action);
  EXPECT_EQ(x.reward, y.reward);
  FrameReplayBuffer other(kFrame, 3, 1, 30);
  EXPECT_THROW(other.load(st, "replay."), nn::CheckpointError);
}

TEST(FrameReplayBuffer, BadUseIsAnError) {
  EXPECT_THROW(FrameReplayBuffer(kFrame, 3, 1, 3), std::invalid_argument);  // capacity <= stack
  EXPECT_THROW(FrameReplayBuffer({0, 2, 2}, 3, 1, 10), std::invalid_argument);
  FrameReplayBuffer buffer(kFrame, 3, 1, 10);
  const float a = 0;
  EXPECT_THROW(buffer.add(&a, 0, 1, frame(1).data()), std::logic_error);
  Batch batch;
  batch.resize(4, buffer.observation_size(), 1);
  Rng rng(1);
  EXPECT_THROW(buffer.sample(batch, rng), std::logic_error);  // nothing stored
  fill(buffer, 1, 3);
  Batch wrong;
  wrong.resize(4, kFrame.size(), 1);
  EXPECT_THROW(buffer.sample(wrong, rng), std::invalid_argument);
}

}  // namespace
}  // namespace ntk_sac::sac
