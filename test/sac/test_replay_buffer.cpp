// Replay buffer: one stored observation per step, wrap-around, exact capacity, seeded uniform
// sampling, memory per transition, and checkpoint round trip.
#include <gtest/gtest.h>

#include <map>
#include <vector>

#include "ntk_sac/sac/replay_buffer.h"
#include "ntk_sac/support/allocation_counter.h"

namespace ntk_sac::sac {
namespace {

// Observation of (episode, t): [1000 e + t, -t]; action [1000 e + t]; reward t.
void add_episode(ReplayBuffer& rb, int episode, int length) {
  for (int t = 0; t < length; ++t) {
    const float obs[2] = {float(1000 * episode + t), float(-t)};
    const float next[2] = {float(1000 * episode + t + 1), float(-(t + 1))};
    const float action[1] = {float(1000 * episode + t)};
    rb.add(obs, action, float(t), next, t == length - 1 && episode % 2 ? 0.f : 1.f);
  }
}

void expect_consistent(const float* obs, const float* action, float reward, const float* next) {
  EXPECT_EQ(next[0], obs[0] + 1);
  EXPECT_EQ(next[1], obs[1] - 1);
  EXPECT_EQ(action[0], obs[0]);
  EXPECT_EQ(reward, -obs[1]);
}

// Heap bytes in use, as glibc's allocator counts them (large blocks are mmapped).
using support::heap_bytes;  // glibc's or AddressSanitizer's count

TEST(ReplayBuffer, StoresEachObservationOnce) {
  // pytorch_sac's buffer keeps obs and next_obs per transition: 2 obs_dim + action + 2 floats.
  const int obs_dim = 50, action_dim = 1, capacity = 20000, length = 1000;
  const double two_copies = 4.0 * capacity * (2 * obs_dim + action_dim + 2);
  std::vector<float> obs(obs_dim), next(obs_dim), action(action_dim, 0.5f);
  const std::size_t before = heap_bytes();
  ReplayBuffer rb(obs_dim, action_dim, capacity, length);
  // Full (past its capacity), so that whatever it allocates on the way is counted.
  for (int t = 0; t < capacity + 2 * length; ++t) {
    for (int i = 0; i < obs_dim; ++i) obs[std::size_t(i)] = float(t * 100 + i);
    for (int i = 0; i < obs_dim; ++i) next[std::size_t(i)] = float((t + 1) * 100 + i);
    rb.add(obs.data(), action.data(), float(t), next.data(), 1.f);
  }
  const double allocated = double(heap_bytes() - before);
  // One copy of each observation (plus one per episode boundary) is about half of that.
  EXPECT_LT(allocated, 0.55 * two_copies);
  EXPECT_GE(allocated, 4.0 * capacity * (obs_dim + action_dim + 1));
  // And every transition reads back whole: next_obs of step t is what was given for it.
  std::vector<float> o(obs_dim), n(obs_dim), a(action_dim);
  float reward, not_done;
  for (int i = 0; i < rb.size(); i += 97) {
    rb.transition(i, o.data(), a.data(), &reward, n.data(), &not_done);
    for (int k = 0; k < obs_dim; ++k) {
      ASSERT_EQ(o[std::size_t(k)], reward * 100 + float(k)) << i;
      ASSERT_EQ(n[std::size_t(k)], (reward + 1) * 100 + float(k)) << i;
    }
  }
}

TEST(ReplayBuffer, WrapAroundKeepsTheNewestCapacityTransitions) {
  const int capacity = 25, length = 7;
  ReplayBuffer rb(2, 1, capacity, length);
  for (int e = 0; e < 40; ++e) {
    add_episode(rb, e, length);
    EXPECT_EQ(rb.size(), std::min<std::int64_t>(capacity, (e + 1) * length));
  }
  // Oldest to newest: the last 25 of 280 transitions, consecutive in (episode, t) order.
  std::vector<std::pair<int, int>> expected;
  for (int e = 0; e < 40; ++e)
    for (int t = 0; t < length; ++t) expected.emplace_back(e, t);
  expected.erase(expected.begin(), expected.end() - capacity);
  for (int i = 0; i < capacity; ++i) {
    float obs[2], next[2], action[1], reward, not_done;
    rb.transition(i, obs, action, &reward, next, &not_done);
    expect_consistent(obs, action, reward, next);
    EXPECT_EQ(obs[0], 1000 * expected[i].first + expected[i].second) << i;
    const bool last = expected[i].second == length - 1;
    EXPECT_EQ(not_done, last && expected[i].first % 2 ? 0.f : 1.f);
  }
}

TEST(ReplayBuffer, ShortEpisodesNeverExceedCapacity) {
  ReplayBuffer rb(2, 1, 20, 10);  // episodes shorter than the hint: more boundary entries
  for (int e = 0; e < 50; ++e) add_episode(rb, e, 1 + e % 3);
  EXPECT_LE(rb.size(), 20);
  EXPECT_GE(rb.size(), 10);
  for (int i = 0; i < rb.size(); ++i) {
    float obs[2], next[2], action[1], reward, not_done;
    rb.transition(i, obs, action, &reward, next, &not_done);
    expect_consistent(obs, action, reward, next);
  }
}

TEST(ReplayBuffer, SamplingIsSeededUniformAndConsistent) {
  ReplayBuffer rb(2, 1, 30, 6);
  for (int e = 0; e < 10; ++e) add_episode(rb, e, 6);  // 60 added, 30 kept (5 episodes)
  ASSERT_EQ(rb.size(), 30);
  Batch b1, b2;
  b1.resize(64, 2, 1);
  b2.resize(64, 2, 1);
  Rng r1(42), r2(42);
  std::map<float, int> counts;
  const int rounds = 3000;
  for (int k = 0; k < rounds; ++k) {
    rb.sample(b1, r1);
    rb.sample(b2, r2);
    ASSERT_EQ(b1.obs, b2.obs);
    ASSERT_EQ(b1.next_obs, b2.next_obs);
    for (int i = 0; i < b1.size(); ++i) {
      expect_consistent(b1.obs.row(i).data(), b1.action.row(i).data(), b1.reward(i, 0),
                        b1.next_obs.row(i).data());
      ASSERT_GE(b1.obs(i, 0), 5000.f);  // never an evicted transition
      ++counts[b1.obs(i, 0)];
    }
  }
  ASSERT_EQ(counts.size(), 30u);
  const double expected = rounds * 64.0 / 30;  // 6400; binomial sd ~ 79
  for (const auto& [obs, n] : counts) EXPECT_NEAR(n, expected, 5 * 79) << obs;
  Rng r3(43);
  rb.sample(b2, r3);
  EXPECT_NE(b1.obs, b2.obs);
}

TEST(ReplayBuffer, SaveLoadRoundTripSamplesTheSame) {
  ReplayBuffer rb(2, 1, 30, 6);
  for (int e = 0; e < 8; ++e) add_episode(rb, e, 6);
  nn::SafeTensors st;
  rb.save(st, "replay.");
  ReplayBuffer copy(2, 1, 30, 6);
  copy.load(st, "replay.");
  EXPECT_EQ(copy.size(), rb.size());
  // Both continue identically, including further wrap-around.
  add_episode(rb, 8, 6);
  add_episode(copy, 8, 6);
  Batch a, b;
  a.resize(100, 2, 1);
  b.resize(100, 2, 1);
  Rng ra(1), rb_rng(1);
  rb.sample(a, ra);
  copy.sample(b, rb_rng);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.not_done, b.not_done);
  ReplayBuffer other(2, 1, 31, 6);
  EXPECT_THROW(other.load(st, "replay."), nn::CheckpointError);
}

TEST(ReplayBuffer, EmptyBufferRefusesToSample) {
  ReplayBuffer rb(2, 1, 10, 5);
  Batch b;
  b.resize(4, 2, 1);
  Rng r(1);
  EXPECT_THROW(rb.sample(b, r), std::logic_error);
}

}  // namespace
}  // namespace ntk_sac::sac
