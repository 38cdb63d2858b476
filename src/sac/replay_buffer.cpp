#include "ntk_sac/sac/replay_buffer.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "ntk_sac/sac/metadata.h"

namespace ntk_sac::sac {

void Batch::resize(int batch, int obs_dim, int action_dim) {
  obs.resize(batch, obs_dim);
  action.resize(batch, action_dim);
  reward.resize(batch, 1);
  next_obs.resize(batch, obs_dim);
  not_done.resize(batch, 1);
}

ReplayBuffer::ReplayBuffer(int obs_dim, int action_dim, std::int64_t capacity, int episode_length)
    : obs_dim_(obs_dim), action_dim_(action_dim), capacity_(capacity) {
  if (obs_dim <= 0 || action_dim <= 0 || capacity <= 0 || episode_length <= 0)
    throw std::invalid_argument(
        "ReplayBuffer: dimensions, capacity and episode length must be "
        "positive");
  // One final-observation entry per episode in the window, one pending entry, one of slack.
  entries_ = capacity + capacity / episode_length + 2;
  // new T[] without () leaves the memory untouched: only written pages become resident.
  obs_.reset(new float[std::size_t(entries_) * obs_dim]);
  action_.reset(new float[std::size_t(entries_) * action_dim]);
  reward_.reset(new float[std::size_t(entries_)]);
  not_done_.reset(new float[std::size_t(entries_)]);
  starts_transition_.reset(new std::uint8_t[std::size_t(entries_)]);
}

std::size_t ReplayBuffer::bytes_per_entry() const {
  return sizeof(float) * std::size_t(obs_dim_ + action_dim_ + 2) + 1;
}

void ReplayBuffer::evict_oldest() {
  // Drop the oldest transition, then any final observations that no transition needs any more
  // (the newest live entry always stays: it is the pending observation).
  do {
    if (starts_transition_[tail_]) --transitions_;
    tail_ = wrap(tail_ + 1);
    --live_;
  } while (live_ > 1 && !starts_transition_[tail_]);
}

void ReplayBuffer::push_entry(const float* obs) {
  if (live_ == entries_) evict_oldest();
  const std::int64_t e = wrap(tail_ + live_);
  std::memcpy(obs_at(e), obs, sizeof(float) * std::size_t(obs_dim_));
  starts_transition_[e] = 0;
  ++live_;
  high_water_ = std::max(high_water_, e + 1);
}

void ReplayBuffer::add(const float* obs, const float* action, float reward, const float* next_obs,
                       float not_done_no_max) {
  std::int64_t last = live_ > 0 ? wrap(tail_ + live_ - 1) : -1;
  const bool continues = last >= 0 && !starts_transition_[last] &&
                         std::memcmp(obs_at(last), obs, sizeof(float) * obs_dim_) == 0;
  if (!continues) {
    push_entry(obs);
    last = wrap(tail_ + live_ - 1);
  }
  std::memcpy(action_.get() + last * action_dim_, action, sizeof(float) * action_dim_);
  reward_[last] = reward;
  not_done_[last] = not_done_no_max;
  starts_transition_[last] = 1;
  ++transitions_;
  push_entry(next_obs);
  while (transitions_ > capacity_) evict_oldest();
}

void ReplayBuffer::sample(Batch& batch, Rng& rng) const {
  if (transitions_ == 0) throw std::logic_error("ReplayBuffer::sample: the buffer is empty");
  const int b = batch.size();
  for (int i = 0; i < b; ++i) {
    std::int64_t e;
    do {  // uniform over transitions: entries without one are rejected (about 1 per episode)
      e = wrap(tail_ + std::int64_t(uniform_index(rng, std::uint64_t(live_))));
    } while (!starts_transition_[e]);
    std::memcpy(batch.obs.row(i).data(), obs_at(e), sizeof(float) * obs_dim_);
    std::memcpy(batch.next_obs.row(i).data(), obs_at(wrap(e + 1)), sizeof(float) * obs_dim_);
    std::memcpy(batch.action.row(i).data(), action_.get() + e * action_dim_,
                sizeof(float) * action_dim_);
    batch.reward(i, 0) = reward_[e];
    batch.not_done(i, 0) = not_done_[e];
  }
}

void ReplayBuffer::transition(std::int64_t i, float* obs, float* action, float* reward,
                              float* next_obs, float* not_done) const {
  if (i < 0 || i >= transitions_) throw std::out_of_range("ReplayBuffer::transition");
  for (std::int64_t k = 0; k < live_; ++k) {
    const std::int64_t e = wrap(tail_ + k);
    if (!starts_transition_[e] || i-- > 0) continue;
    std::memcpy(obs, obs_at(e), sizeof(float) * obs_dim_);
    std::memcpy(next_obs, obs_at(wrap(e + 1)), sizeof(float) * obs_dim_);
    std::memcpy(action, action_.get() + e * action_dim_, sizeof(float) * action_dim_);
    *reward = reward_[e];
    *not_done = not_done_[e];
    return;
  }
}

void ReplayBuffer::save(nn::SafeTensors& st, const std::string& prefix) const {
  const auto n = std::size_t(live_);
  std::vector<float> obs(n * obs_dim_), action(n * action_dim_, 0.f), reward(n, 0.f),
      not_done(n, 0.f), starts(n, 0.f);
  for (std::size_t k = 0; k < n; ++k) {
    const std::int64_t e = wrap(tail_ + std::int64_t(k));
    std::memcpy(&obs[k * obs_dim_], obs_at(e), sizeof(float) * obs_dim_);
    if (!starts_transition_[e]) continue;
    std::memcpy(&action[k * action_dim_], action_.get() + e * action_dim_,
                sizeof(float) * action_dim_);
    reward[k] = reward_[e];
    not_done[k] = not_done_[e];
    starts[k] = 1.f;
  }
  const auto rows = std::int64_t(n);
  st.add(prefix + "obs", {rows, obs_dim_}, obs.data());
  st.add(prefix + "action", {rows, action_dim_}, action.data());
  st.add(prefix + "reward", {rows}, reward.data());
  st.add(prefix + "not_done_no_max", {rows}, not_done.data());
  st.add(prefix + "starts_transition", {rows}, starts.data());
  st.metadata[prefix + "entries"] = std::to_string(live_);
  st.metadata[prefix + "capacity"] = std::to_string(capacity_);
}

void ReplayBuffer::load(const nn::SafeTensors& st, const std::string& prefix) {
  metadata_integer(st, prefix + "capacity", capacity_, capacity_);  // this run's
  const std::int64_t n = metadata_integer(st, prefix + "entries", 0, entries_);
  const auto count = std::size_t(n);
  std::vector<float> reward(count), not_done(count), starts(count);
  st.read(prefix + "obs", {n, obs_dim_}, obs_.get());
  st.read(prefix + "action", {n, action_dim_}, action_.get());
  st.read(prefix + "reward", {n}, reward.data());
  st.read(prefix + "not_done_no_max", {n}, not_done.data());
  st.read(prefix + "starts_transition", {n}, starts.data());
  tail_ = 0;
  live_ = n;
  high_water_ = n;
  transitions_ = 0;
  for (std::int64_t k = 0; k < n; ++k) {
    reward_[k] = reward[std::size_t(k)];
    not_done_[k] = not_done[std::size_t(k)];
    starts_transition_[k] = starts[std::size_t(k)] != 0.f;
    transitions_ += starts_transition_[k];
  }
}

}  // namespace ntk_sac::sac
