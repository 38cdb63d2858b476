// Replay buffer of pixel transitions for pixel SAC (pytorch_sac_ae: frame_stack 3).
//
// Each 8-bit frame is stored once, in a ring of frames numbered in arrival order. The observation
// of frame f is the stack of frames f-k+1 .. f of its episode, oldest first along the channels,
// with the episode's first frame standing in for frames before its start (as SAC-AE's FrameStack
// fills the stack at reset); the next observation is the stack ending at f+1. Stacks are built
// when sampled, as floats divided by 255. A transition is sampled only while every frame of both
// stacks is still in the ring. Bytes per transition: one frame (C H W) plus 4 (action_dim + 2)
// plus 9 of bookkeeping: SAC-AE stores two stacks of k frames for each.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/replay_buffer.h"

namespace ntk_sac::sac {

class FrameReplayBuffer {
 public:
  /// `capacity` frames (every transition and every episode's first frame takes one).
  FrameReplayBuffer(nn::ImageShape frame, int stack, int action_dim, std::int64_t capacity);

  /// Starts an episode at its first frame (C H W bytes, channels first).
  void begin_episode(const std::uint8_t* frame);
  /// The transition from the newest frame: its action, reward, bootstrap flag and next frame.
  void add(const float* action, float reward, float not_done_no_max,
           const std::uint8_t* next_frame);
  /// Fills `batch` (sized by resize(B, observation_size(), action_dim)) with transitions drawn
  /// uniformly with replacement among those that can be sampled.
  void sample(Batch& batch, Rng& rng) const;

  /// Transitions that can be sampled now (O(stack)).
  std::int64_t size() const;
  std::int64_t capacity() const { return capacity_; }
  int observation_size() const { return stack_ * frame_.size(); }
  int action_dim() const { return action_dim_; }
  /// The k-th transition that can be sampled, oldest first (k < size(); O(frames) to find), as
  /// sample() writes one: the stacks as floats / 255.
  void transition(std::int64_t k, float* obs, float* action, float* reward, float* next_obs,
                  float* not_done) const;
  std::size_t bytes_per_frame() const;
  /// The stack ending at frame number f (whose frames must be stored), as floats / 255.
  void stack_at(std::int64_t f, float* out) const;

  /// The stored frames in age order under `prefix` (frames as U8 [n, C, H, W], action, reward,
  /// not_done_no_max, starts_transition, episode_offset: frames back to the episode's first) and
  /// the counters in metadata; load() restores exactly that state, or throws nn::CheckpointError
  /// naming what does not fit this buffer.
  void save(nn::SafeTensors& st, const std::string& prefix) const;
  void load(const nn::SafeTensors& st, const std::string& prefix);

 private:
  std::int64_t slot(std::int64_t f) const { return f % capacity_; }
  bool sampleable(std::int64_t f) const;  // the transition from frame f
  void copy_transition(std::int64_t f, float* obs, float* action, float* reward, float* next_obs,
                       float* not_done) const;
  void store(const std::uint8_t* frame, std::int64_t episode_start);

  nn::ImageShape frame_;
  int stack_, action_dim_;
  std::int64_t capacity_;
  std::unique_ptr<std::uint8_t[]> pixels_;
  std::unique_ptr<float[]> action_, reward_, not_done_;
  std::unique_ptr<std::int64_t[]> episode_start_;  // frame number of each frame's first frame
  std::unique_ptr<std::uint8_t[]> starts_transition_;
  std::int64_t frames_ = 0;       // frames ever added; the ring holds the newest `capacity_`
  std::int64_t transitions_ = 0;  // transitions whose first frame is in the ring
  bool in_episode_ = false;
};

}  // namespace ntk_sac::sac
