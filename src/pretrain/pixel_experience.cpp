#include "ntk_sac/pretrain/pixel_experience.h"

#include <map>
#include <stdexcept>
#include <tuple>

namespace ntk_sac::pretrain {

int pixel_action_repeat(const std::string& task) {
  static const std::pair<const char*, int> planet[] = {{"cartpole_", 8}, {"reacher_", 4},
                                                       {"cheetah_", 4},  {"ball_in_cup_", 4},
                                                       {"finger_", 2},   {"walker_", 2}};
  for (const auto& [domain, repeat] : planet)
    if (task.rfind(domain, 0) == 0) return repeat;
  return 2;
}

template <typename T>
void PixelExperience::observation(std::int64_t row, T* out) const {
  const std::size_t n = std::size_t(frame.size());
  for (int k = 0; k < frame_stack; ++k) {
    const std::uint8_t* f =
        pixels.data() + std::size_t(stacks[std::size_t(row * frame_stack + k)]) * n;
    for (std::size_t i = 0; i < n; ++i) out[std::size_t(k) * n + i] = T(f[i]) / T(255);
  }
}

template void PixelExperience::observation<float>(std::int64_t, float*) const;
template void PixelExperience::observation<double>(std::int64_t, double*) const;

PixelExperience make_pixel_experience(const std::vector<Transition>& transitions,
                                      const std::vector<Frame>& frames, int frame_stack,
                                      int image_size) {
  if (frame_stack < 1) throw std::invalid_argument("pixel experience: frame_stack must be >= 1");
  PixelExperience e;
  e.states = make_experience(transitions);
  e.frame = {3, image_size, image_size};
  e.frame_stack = frame_stack;
  const std::size_t n = std::size_t(e.frame.size());
  using Key = std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>;  // source, episode, step
  std::map<Key, std::int64_t> index;
  e.pixels.resize(frames.size() * n);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Frame& f = frames[i];
    const std::string which = "frame " + std::to_string(i) + " (episode " +
                              std::to_string(f.episode) + ", step " + std::to_string(f.step) + ")";
    if (f.task != e.states.task)
      throw std::invalid_argument(which + " is of task '" + f.task + "', the transitions of '" +
                                  e.states.task + "'");
    if (f.width != image_size || f.height != image_size || f.rgb.size() != n)
      throw std::invalid_argument(
          which + " is " + std::to_string(f.width) + "x" + std::to_string(f.height) + " with " +
          std::to_string(f.rgb.size()) + " bytes, expected " + std::to_string(image_size) + "x" +
          std::to_string(image_size) + " RGB (" + std::to_string(n) + " bytes)");
    if (!index.emplace(Key{f.source, f.episode, f.step}, std::int64_t(i)).second)
      throw std::invalid_argument(which + " appears twice");
    // Rows top-down, pixels RGB (H W C) to channels first (C H W), as the encoder takes them.
    std::uint8_t* out = e.pixels.data() + i * n;
    const std::size_t plane = std::size_t(image_size) * std::size_t(image_size);
    for (std::size_t p = 0; p < plane; ++p)
      for (std::size_t c = 0; c < 3; ++c) out[c * plane + p] = f.rgb[p * 3 + c];
  }
  e.stacks.resize(transitions.size() * std::size_t(frame_stack));
  for (std::size_t r = 0; r < transitions.size(); ++r) {
    const Transition& t = transitions[r];
    for (int k = 0; k < frame_stack; ++k) {
      const int back = frame_stack - 1 - k;
      const std::uint32_t step = t.step >= std::uint32_t(back) ? t.step - std::uint32_t(back) : 0;
      const auto found = index.find(Key{t.source, t.episode, step});
      if (found == index.end())
        throw std::invalid_argument("transition " + std::to_string(r) + " (episode " +
                                    std::to_string(t.episode) + ", step " + std::to_string(t.step) +
                                    ") has no frame of step " + std::to_string(step));
      e.stacks[r * std::size_t(frame_stack) + std::size_t(k)] = found->second;
    }
  }
  return e;
}

}  // namespace ntk_sac::pretrain
