// Replay buffer of (s, a, r, s', not_done_no_max) transitions, sized in transitions.
//
// Storage is one ring of entries, each an observation plus, when a transition starts there, its
// action, reward and bootstrap flag. The next observation of the transition in entry k is the
// observation of entry k+1, so within an episode every observation is stored once; an episode's
// final observation takes an entry of its own that starts no transition. Bytes per transition:
// 4 (obs_dim + action_dim + 2) + 1, plus one extra entry per episode (docs/sac.md).
// Memory is allocated uninitialised, so pages the run never reaches are never resident.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/nn/tensor.h"
#include "ntk_sac/sac/random.h"

namespace ntk_sac::sac {

/// A sampled batch, one transition per row. Preallocated once and refilled by sample().
struct Batch {
  nn::MatrixF obs, action, reward, next_obs, not_done;  // B x O, B x A, B x 1, B x O, B x 1
  void resize(int batch, int obs_dim, int action_dim);
  int size() const { return int(obs.rows()); }
};

class ReplayBuffer {
 public:
  /// `episode_length` is the longest-lived episode length expected (agent steps); it sizes the
  /// entries for the per-episode final observations, so that `capacity` transitions fit.
  ReplayBuffer(int obs_dim, int action_dim, std::int64_t capacity, int episode_length = 1000);

  /// Adds one transition. If `obs` equals (bit for bit) the observation left by the previous
  /// add, it is not stored again. not_done_no_max = 0 stops bootstrapping (true terminals only).
  void add(const float* obs, const float* action, float reward, const float* next_obs,
           float not_done_no_max);
  /// Fills `batch` (already sized) with transitions drawn uniformly with replacement.
  void sample(Batch& batch, Rng& rng) const;

  std::int64_t size() const { return transitions_; }
  std::int64_t capacity() const { return capacity_; }
  std::int64_t entry_capacity() const { return entries_; }
  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  /// Bytes of storage one entry takes, and bytes reserved (virtual) for all entries.
  std::size_t bytes_per_entry() const;
  std::size_t reserved_bytes() const { return bytes_per_entry() * std::size_t(entries_); }
  /// Bytes of the entries written so far (what is resident), over the transitions stored.
  std::size_t used_bytes() const { return bytes_per_entry() * std::size_t(high_water_); }

  /// Observation of the newest entry (the pending next observation), or nullptr when empty.
  const float* newest_observation() const {
    return live_ ? obs_at(wrap(tail_ + live_ - 1)) : nullptr;
  }
  /// Transition i in age order (0 = oldest), for tests and tools.
  void transition(std::int64_t i, float* obs, float* action, float* reward, float* next_obs,
                  float* not_done) const;

  /// Contents in age order under `prefix` ("replay."), and back (the buffer must have the same
  /// dimensions and capacity).
  void save(nn::SafeTensors& st, const std::string& prefix) const;
  void load(const nn::SafeTensors& st, const std::string& prefix);

 private:
  std::int64_t wrap(std::int64_t i) const { return i >= entries_ ? i - entries_ : i; }
  float* obs_at(std::int64_t e) const { return obs_.get() + e * obs_dim_; }
  void push_entry(const float* obs);  // appends an entry without a transition, evicting if full
  void evict_oldest();

  int obs_dim_, action_dim_;
  std::int64_t capacity_, entries_;
  std::unique_ptr<float[]> obs_, action_, reward_, not_done_;
  std::unique_ptr<std::uint8_t[]> starts_transition_;
  std::int64_t tail_ = 0;  // oldest live entry
  std::int64_t live_ = 0;  // live entries from tail_
  std::int64_t transitions_ = 0;
  std::int64_t high_water_ = 0;  // entries ever written (<= entries_)
};

}  // namespace ntk_sac::sac
