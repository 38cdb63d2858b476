// Experience from pixels for the pretraining of convolutional critics: the transitions of a task
// (states and actions, as experience.h) and every camera frame of their episodes once, stacked
// into observations only when asked. ROS-free: the bag library converts ntk_sac/Frame messages.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ntk_sac/nn/conv.h"
#include "ntk_sac/pretrain/experience.h"

namespace ntk_sac::pretrain {

/// One RGB frame of an episode: what the task's camera shows after `step` agent steps (0: right
/// after the reset). Transition (episode, k) observes the stack ending at frame k.
struct Frame {
  std::string task;
  std::uint32_t episode = 0;
  std::uint32_t step = 0;
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< height * width * 3, rows top-down (as tasks::Image)
  std::uint32_t source = 0;       ///< as Transition::source
};

/// The PlaNet protocol's action repeat of the pixel tasks (cartpole 8; reacher, cheetah and
/// ball_in_cup 4; finger and walker 2), by domain; 2 (the Dreamer benchmark's) for the others.
int pixel_action_repeat(const std::string& task);

/// Transitions with their frames: `states` pairs (s, a) with (s', a') as make_experience does;
/// the pixel observation of row r is the stack of frame_stack frames ending at its step's frame,
/// oldest first along the channels, the episode's first frame standing in for frames before its
/// start (SAC-AE's FrameStack at reset, FrameReplayBuffer's layout).
struct PixelExperience {
  Experience states;
  nn::ImageShape frame;  ///< 3 x H x W
  int frame_stack = 0;
  std::vector<std::uint8_t> pixels;  ///< every frame once, channels first (C H W)
  std::vector<std::int64_t>
      stacks;  ///< per row, frame_stack frame indices into pixels, oldest first

  int observation_size() const { return frame_stack * frame.size(); }
  std::int64_t num_frames() const {
    return frame.size() ? std::int64_t(pixels.size()) / frame.size() : 0;
  }
  /// The observation of row r as observation_size() values in [0, 1] (pixels / 255).
  template <typename T>
  void observation(std::int64_t row, T* out) const;
};

/// Builds the pixel experience: every frame (task, width, height checked; one per source,
/// episode and step) converted to channels first, and each transition's stack. Throws
/// std::invalid_argument naming the frame that has a wrong size, task or duplicate, and the
/// transition whose frames are missing.
PixelExperience make_pixel_experience(const std::vector<Transition>& transitions,
                                      const std::vector<Frame>& frames, int frame_stack,
                                      int image_size);

/// collect_random() rendering the task's camera too: `frame_sink` gets frame 0 of an episode
/// after its reset and frame k + 1 after transition k (before the next transition), each
/// image_size x image_size. Throws std::runtime_error if rendering is not possible (no EGL).
std::int64_t collect_random_pixels(const CollectOptions& options, int image_size,
                                   const std::function<void(const Transition&)>& sink,
                                   const std::function<void(const Frame&)>& frame_sink,
                                   const std::atomic<bool>* stop = nullptr);

}  // namespace ntk_sac::pretrain
