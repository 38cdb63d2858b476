#include "ntk_sac/sac/frame_replay_buffer.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace ntk_sac::sac {

FrameReplayBuffer::FrameReplayBuffer(nn::ImageShape frame, int stack, int action_dim,
                                     std::int64_t capacity)
    : frame_(frame), stack_(stack), action_dim_(action_dim), capacity_(capacity) {
  if (frame.channels < 1 || frame.height < 1 || frame.width < 1 || stack < 1 || action_dim < 1 ||
      capacity < stack + 1)
    throw std::invalid_argument(
        "FrameReplayBuffer: needs a frame of at least 1x1x1, stack >= 1, action_dim >= 1 and a "
        "capacity of more than stack frames; got " +
        std::to_string(frame.channels) + "x" + std::to_string(frame.height) + "x" +
        std::to_string(frame.width) + ", stack " + std::to_string(stack) + ", action_dim " +
        std::to_string(action_dim) + ", capacity " + std::to_string(capacity));
  const auto n = std::size_t(capacity);
  // Uninitialised: pages the run never reaches are never resident.
  pixels_.reset(new std::uint8_t[n * std::size_t(frame.size())]);
  action_.reset(new float[n * std::size_t(action_dim)]);
  reward_.reset(new float[n]);
  not_done_.reset(new float[n]);
  episode_start_.reset(new std::int64_t[n]);
  starts_transition_.reset(new std::uint8_t[n]);
}

std::size_t FrameReplayBuffer::bytes_per_frame() const {
  return std::size_t(frame_.size()) + sizeof(float) * std::size_t(action_dim_ + 2) +
         sizeof(std::int64_t) + 1;
}

void FrameReplayBuffer::store(const std::uint8_t* frame, std::int64_t episode_start) {
  const std::int64_t s = slot(frames_);
  if (frames_ >= capacity_ && starts_transition_[s]) --transitions_;  // evicts the oldest frame
  std::memcpy(pixels_.get() + s * frame_.size(), frame, std::size_t(frame_.size()));
  episode_start_[s] = episode_start;
  starts_transition_[s] = 0;
  ++frames_;
}

void FrameReplayBuffer::begin_episode(const std::uint8_t* frame) {
  store(frame, frames_);
  in_episode_ = true;
}

void FrameReplayBuffer::add(const float* action, float reward, float not_done_no_max,
                            const std::uint8_t* next_frame) {
  if (!in_episode_) throw std::logic_error("FrameReplayBuffer::add before begin_episode");
  const std::int64_t s = slot(frames_ - 1);
  std::copy(action, action + action_dim_, action_.get() + s * action_dim_);
  reward_[s] = reward;
  not_done_[s] = not_done_no_max;
  starts_transition_[s] = 1;
  ++transitions_;
  store(next_frame, episode_start_[s]);
}

bool FrameReplayBuffer::sampleable(std::int64_t f) const {
  const std::int64_t oldest = std::max<std::int64_t>(0, frames_ - capacity_);
  if (f < oldest || f + 1 >= frames_ || !starts_transition_[slot(f)]) return false;
  return std::max(f - stack_ + 1, episode_start_[slot(f)]) >= oldest;
}

std::int64_t FrameReplayBuffer::size() const {
  // Every stored transition but those whose stack reaches back past the oldest frame, which can
  // only start in the oldest stack - 1 frames.
  const std::int64_t oldest = std::max<std::int64_t>(0, frames_ - capacity_);
  std::int64_t n = transitions_;
  for (std::int64_t f = oldest; f < std::min(oldest + stack_ - 1, frames_ - 1); ++f)
    n -= starts_transition_[slot(f)] && !sampleable(f);
  return n;
}

void FrameReplayBuffer::stack_at(std::int64_t f, float* out) const {
  const std::int64_t start = episode_start_[slot(f)];
  const int size = frame_.size();
  for (int j = 0; j < stack_; ++j) {
    const std::int64_t g = std::max(f - (stack_ - 1) + j, start);
    nn::VectorMap<float>(out + std::size_t(j) * size, size) =
        Eigen::Map<const Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1>>(
            pixels_.get() + slot(g) * size, size)
            .cast<float>() *
        (1.f / 255.f);
  }
}

void FrameReplayBuffer::sample(Batch& batch, Rng& rng) const {
  const std::int64_t oldest = std::max<std::int64_t>(0, frames_ - capacity_);
  if (size() == 0) throw std::logic_error("FrameReplayBuffer::sample: no transition to sample");
  if (batch.obs.cols() != observation_size() || batch.action.cols() != action_dim_)
    throw std::invalid_argument("FrameReplayBuffer::sample: batch is sized for observations of " +
                                std::to_string(batch.obs.cols()) + " and actions of " +
                                std::to_string(batch.action.cols()) + ", the buffer holds " +
                                std::to_string(observation_size()) + " and " +
                                std::to_string(action_dim_));
  for (int i = 0; i < batch.size(); ++i) {
    std::int64_t f;
    do {  // rejects the episodes' final frames and stacks reaching evicted frames
      f = oldest + std::int64_t(uniform_index(rng, std::uint64_t(frames_ - 1 - oldest)));
    } while (!sampleable(f));
    copy_transition(f, batch.obs.row(i).data(), batch.action.row(i).data(), &batch.reward(i, 0),
                    batch.next_obs.row(i).data(), &batch.not_done(i, 0));
  }
}

void FrameReplayBuffer::copy_transition(std::int64_t f, float* obs, float* action, float* reward,
                                        float* next_obs, float* not_done) const {
  stack_at(f, obs);
  stack_at(f + 1, next_obs);
  const std::int64_t s = slot(f);
  std::copy(action_.get() + s * action_dim_, action_.get() + (s + 1) * action_dim_, action);
  *reward = reward_[s];
  *not_done = not_done_[s];
}

void FrameReplayBuffer::transition(std::int64_t k, float* obs, float* action, float* reward,
                                   float* next_obs, float* not_done) const {
  if (k < 0 || k >= size())
    throw std::out_of_range("FrameReplayBuffer::transition: " + std::to_string(k) + " of " +
                            std::to_string(size()));
  std::int64_t f = std::max<std::int64_t>(0, frames_ - capacity_);
  for (std::int64_t seen = -1;; ++f)
    if (sampleable(f) && ++seen == k) break;
  copy_transition(f, obs, action, reward, next_obs, not_done);
}

void FrameReplayBuffer::save(nn::SafeTensors& st, const std::string& prefix) const {
  const std::int64_t oldest = std::max<std::int64_t>(0, frames_ - capacity_), n = frames_ - oldest;
  const auto size = std::size_t(frame_.size()), a = std::size_t(action_dim_);
  const auto rows = static_cast<std::size_t>(n);
  std::vector<std::uint8_t> pixels(rows * size);
  std::vector<float> action(rows * a), reward(rows), not_done(rows), starts(rows);
  std::vector<double> offset(rows);
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int64_t f = oldest + k, s = slot(f);
    const auto i = std::size_t(k);
    std::memcpy(&pixels[i * size], pixels_.get() + s * frame_.size(), size);
    starts[i] = starts_transition_[s];
    offset[i] = double(f - episode_start_[s]);
    if (!starts_transition_[s]) continue;  // the rest is never read
    std::copy(action_.get() + s * action_dim_, action_.get() + (s + 1) * action_dim_,
              &action[i * a]);
    reward[i] = reward_[s];
    not_done[i] = not_done_[s];
  }
  st.add(prefix + "frames", {n, frame_.channels, frame_.height, frame_.width}, pixels.data());
  st.add(prefix + "action", {n, action_dim_}, action.data());
  st.add(prefix + "reward", {n}, reward.data());
  st.add(prefix + "not_done_no_max", {n}, not_done.data());
  st.add(prefix + "starts_transition", {n}, starts.data());
  st.add(prefix + "episode_offset", {n}, offset.data());
  st.metadata[prefix + "frames_added"] = std::to_string(frames_);
  st.metadata[prefix + "capacity"] = std::to_string(capacity_);
  st.metadata[prefix + "in_episode"] = in_episode_ ? "1" : "0";
}

void FrameReplayBuffer::load(const nn::SafeTensors& st, const std::string& prefix) {
  auto fail = [&](const std::string& what) {
    throw nn::CheckpointError(st.source + ": " + prefix + what);
  };
  if (st.meta(prefix + "capacity") != std::to_string(capacity_))
    fail("capacity is " + st.meta(prefix + "capacity") + " frames, this run's is " +
         std::to_string(capacity_));
  std::int64_t added = -1;
  const std::string& text = st.meta(prefix + "frames_added");
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), added);
  if (ec != std::errc() || end != text.data() + text.size() || added < 0)
    fail("frames_added '" + text + "' is not a count");
  const std::string& in_episode = st.meta(prefix + "in_episode");
  if (in_episode != "0" && in_episode != "1") fail("in_episode '" + in_episode + "' is not 0 or 1");
  const std::int64_t oldest = std::max<std::int64_t>(0, added - capacity_), n = added - oldest;
  const auto size = std::size_t(frame_.size()), a = std::size_t(action_dim_);
  const auto rows = static_cast<std::size_t>(n);
  std::vector<std::uint8_t> pixels(rows * size);
  std::vector<float> action(rows * a), reward(rows), not_done(rows), starts(rows);
  std::vector<double> offset(rows);
  st.read(prefix + "frames", {n, frame_.channels, frame_.height, frame_.width}, pixels.data());
  st.read(prefix + "action", {n, action_dim_}, action.data());
  st.read(prefix + "reward", {n}, reward.data());
  st.read(prefix + "not_done_no_max", {n}, not_done.data());
  st.read(prefix + "starts_transition", {n}, starts.data());
  st.read(prefix + "episode_offset", {n}, offset.data());
  std::int64_t transitions = 0;
  for (std::int64_t k = 0; k < n; ++k) {
    const auto i = std::size_t(k);
    const std::int64_t f = oldest + k;
    if (starts[i] != 0 && starts[i] != 1) fail("starts_transition holds a value not 0 or 1");
    if (!(offset[i] >= 0 && offset[i] <= double(f) && offset[i] == std::floor(offset[i])))
      fail("episode_offset of frame " + std::to_string(f) + " is not in [0, " + std::to_string(f) +
           "]");
    if (starts[i] == 1 && k + 1 == n) fail("the newest frame starts a transition");
  }
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int64_t f = oldest + k, s = slot(f);
    const auto i = std::size_t(k);
    std::memcpy(pixels_.get() + s * frame_.size(), &pixels[i * size], size);
    std::copy(&action[i * a], &action[i * a] + a, action_.get() + s * action_dim_);
    reward_[s] = reward[i];
    not_done_[s] = not_done[i];
    starts_transition_[s] = std::uint8_t(starts[i]);
    episode_start_[s] = f - std::int64_t(offset[i]);
    transitions += starts_transition_[s];
  }
  frames_ = added;
  transitions_ = transitions;
  in_episode_ = in_episode == "1";
}

}  // namespace ntk_sac::sac
