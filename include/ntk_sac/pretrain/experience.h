// Experience for the unsupervised pretraining (Algorithm 1, line 1): transitions of a task and
// the (s, a, s', a') pairs built from them, a' being the action actually taken at s' in the same
// episode. ROS-free: the bag library converts ntk_sac/Transition messages to and from these.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "ntk_sac/nn/tensor.h"

namespace ntk_sac::pretrain {

/// One environment transition (s, a, r, s'), the fields of msg/Transition.msg.
struct Transition {
  std::string task;
  std::uint32_t episode = 0;
  std::uint32_t step = 0;
  std::vector<float> observation;
  std::vector<float> action;
  double reward = 0;
  std::vector<float> next_observation;
  bool terminal = false;
  bool truncated = false;
  /// Where it came from (e.g. which bag): episodes of different sources are never joined.
  std::uint32_t source = 0;
};

/// Every transition's (s, a) and the pairs (x_i, x'_i) = ((s_i, a_i), (s'_i, a'_i)).
struct Experience {
  std::string task;
  int obs_dim = 0;
  int action_dim = 0;
  /// N x (obs_dim + action_dim): concat(s, a) of every transition, in reading order.
  nn::MatrixF state_action;
  /// Pairs as row indices into state_action: first = (s, a), second = (s', a').
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;

  int input_dim() const { return obs_dim + action_dim; }
  std::int64_t num_transitions() const { return state_action.rows(); }
  std::int64_t num_pairs() const { return static_cast<std::int64_t>(pairs.size()); }
};

/// Builds the experience from transitions of one task with consistent dimensions (the bag reader
/// checks those): transition (episode e, step k) pairs with (e, k + 1) of the same source, whose
/// action is a'. Transitions ending an episode have no successor and give no pair. A successor
/// whose observation differs from next_observation is still paired (its s' is the successor's
/// observation) and counted in `mismatched`, if given. Throws std::invalid_argument on
/// inconsistent dimensions or tasks.
Experience make_experience(const std::vector<Transition>& transitions,
                           std::int64_t* mismatched = nullptr);

/// What a stream of transitions lacks or repeats, per (source, episode): messages lost or replayed
/// twice on the way (e.g. `rosbag play` into pretrain_node).
struct StepAudit {
  std::int64_t episodes = 0;    ///< distinct (source, episode)
  std::int64_t missing = 0;     ///< steps absent below an episode's last received step
  std::int64_t duplicates = 0;  ///< (source, episode, step) received again (later copies dropped)
  std::string first_gap;        ///< e.g. "episode 3 steps 17-19" (empty: none)
};

/// The transitions with each (source, episode, step) once (the first received), in order; what
/// was missing or repeated goes to `audit`. A step is missing when a later step of its episode
/// arrived but it did not (from step 0 on): steps lost after an episode's last received one
/// cannot be told from an episode still running.
std::vector<Transition> unique_steps(const std::vector<Transition>& transitions, StepAudit* audit);

/// Row indices of n state-action pairs for an NTK: n sampled without replacement with `seed` across
/// the whole experience, or the first n (seed < 0; consecutive steps of one episode, highly
/// correlated). n is capped at num_transitions().
std::vector<std::int64_t> probe_indices(const Experience& experience, int n, std::int64_t seed);
/// How probe_indices(experience, n, seed) chooses, for outputs: "random 64 of 10000 transitions
/// (seed 0)" or "first 64 of 10000 transitions".
std::string describe_probe(const Experience& experience, int n, std::int64_t seed);
/// The rows `indices` of experience.state_action, in precision T.
template <typename T>
nn::Matrix<T> gather_rows(const nn::MatrixF& rows, const std::vector<std::int64_t>& indices);

struct CollectOptions {
  std::string task;
  int episodes = 100;  ///< the paper: 100 episodes of a random policy
  std::uint64_t seed = 0;
  int action_repeat = 1;  ///< pytorch_sac on DMC: 1
};

/// Runs `episodes` episodes of a uniform random policy (a ~ U[-1, 1]^A) on a task of the tasks
/// library and hands every transition to `sink` as it happens. Episode e starts from reset with a
/// seed derived from (seed, e), so a run is reproducible. A step that makes the simulation
/// unstable is dropped and ends its episode. Once *stop is set, no further episode is started,
/// so what was collected is whole episodes. Returns the number of transitions.
std::int64_t collect_random(const CollectOptions& options,
                            const std::function<void(const Transition&)>& sink,
                            const std::atomic<bool>* stop = nullptr);

}  // namespace ntk_sac::pretrain
