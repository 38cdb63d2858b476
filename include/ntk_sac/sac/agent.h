// Soft actor-critic with pytorch_sac's semantics (agent/sac.py), step by step:
//   agent.explore(obs, step, action)      // uniform random for step < num_seed_steps, else a
//   sample agent.update(step)                    // one gradient step once step >= num_seed_steps
//   ... env.step(action) ...
//   agent.observe(obs, action, reward, next_obs, terminal)
// act(obs, deterministic=true) gives tanh(mu) for evaluation. update(step) is, as pytorch_sac:
// the critic every step; the actor and temperature when step % actor_update_frequency == 0; the
// soft target update when step % critic_target_update_frequency == 0.
#pragma once

#include <cstdint>
#include <string>

#include "ntk_sac/nn/optim.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/actor.h"
#include "ntk_sac/sac/config.h"
#include "ntk_sac/sac/critic.h"
#include "ntk_sac/sac/random.h"
#include "ntk_sac/sac/replay_buffer.h"
#include "ntk_sac/sac/squashed_gaussian.h"

namespace ntk_sac::sac {

/// What one update computed (before its optimiser steps).
struct UpdateStats {
  double critic_loss = 0;  ///< MSE(Q1, y) + MSE(Q2, y)
  double mean_q = 0;       ///< mean of Q1 and Q2 on the batch
  double actor_loss = 0;   ///< mean(alpha logpi - min Q)
  double alpha_loss = 0;   ///< mean(alpha (-logpi - target entropy))
  double alpha_grad = 0;   ///< d alpha_loss / d log_alpha
  double alpha = 0;        ///< temperature used by this update
  double entropy = 0;      ///< -mean(logpi) of the actor's batch sample
  bool actor_updated = false;
  bool target_updated = false;
};

/// The critic an agent with these settings builds (Fourier width 0 resolved to 40 x inputs).
CriticSpec make_critic_spec(int obs_dim, int action_dim, const SacConfig& config);
/// The actor an agent with these settings builds.
ActorSpec make_actor_spec(int obs_dim, int action_dim, const SacConfig& config);

class SacAgent {
 public:
  /// `episode_length` sizes the replay buffer's per-episode entries (agent steps per episode).
  SacAgent(int obs_dim, int action_dim, const SacConfig& config, std::uint64_t seed,
           int episode_length = 1000);
  SacAgent(const SacAgent&) = delete;
  SacAgent& operator=(const SacAgent&) = delete;

  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  const SacConfig& config() const { return config_; }

  /// Policy action in [-1, 1]: tanh(mu) if deterministic, else a sample.
  void act(const float* obs, bool deterministic, float* action);
  /// The training-time action: uniform in [-1, 1] while step < num_seed_steps, else a sample.
  void explore(const float* obs, std::int64_t step, float* action);
  /// Stores a transition. `terminal` is a true terminal (no bootstrap); time limits are not.
  void observe(const float* obs, const float* action, float reward, const float* next_obs,
               bool terminal);
  /// One pytorch_sac update at global step `step` on a sampled batch; false (and nothing done)
  /// while step < num_seed_steps.
  bool update(std::int64_t step, UpdateStats* stats = nullptr);

  // ---- Pieces of an update, on a given batch and given noise (tests, tools) -------------------
  /// The update of update(step) on `batch` with noises next_eps (for a' ~ pi(s')) and eps
  /// (for a~ ~ pi(s)), each B x A.
  void update_on(const Batch& batch, const nn::MatrixF& next_eps, const nn::MatrixF& eps,
                 std::int64_t step, UpdateStats& stats);
  /// Fills critic().gradients() with d(critic loss)/d(theta); no step taken.
  void compute_critic_gradients(const Batch& batch, const nn::MatrixF& next_eps,
                                UpdateStats& stats);
  /// Fills actor().trunk().gradients() with d(actor loss)/d(phi) (the critic's gradients are not
  /// touched) and stats.alpha_grad; no step taken.
  void compute_actor_gradients(const Batch& batch, const nn::MatrixF& eps, UpdateStats& stats);
  void soft_update_target();
  /// Both critics and the target from `critic` (e.g. a pretrained one); same architecture.
  void set_critic(const DoubleQCritic& critic);

  DoubleQCritic& critic() { return critic_; }
  DoubleQCritic& critic_target() { return critic_target_; }
  Actor& actor() { return actor_; }
  const DoubleQCritic& critic() const { return critic_; }
  const DoubleQCritic& critic_target() const { return critic_target_; }
  const Actor& actor() const { return actor_; }
  ReplayBuffer& replay() { return replay_; }
  const ReplayBuffer& replay() const { return replay_; }
  float log_alpha() const { return log_alpha_[0]; }
  void set_log_alpha(float v) { log_alpha_[0] = v; }
  double alpha() const { return std::exp(double(log_alpha_[0])); }
  double target_entropy() const { return target_entropy_; }
  CriticSpec critic_spec() const;

  /// Whole agent state under fixed names (docs/sac.md): critic.*, critic_target.*, actor.*,
  /// log_alpha, {critic,actor,log_alpha}_optimizer.{exp_avg,exp_avg_sq} (+ step in metadata),
  /// random-generator states, and the replay buffer (replay.*) when `with_replay`.
  void save(nn::SafeTensors& st, bool with_replay = true) const;
  void load(const nn::SafeTensors& st, bool with_replay = true);

 private:
  int obs_dim_, action_dim_;
  SacConfig config_;
  double target_entropy_;
  bool parallel_critics_;
  DoubleQCritic critic_, critic_target_;
  Actor actor_;
  nn::VectorF log_alpha_, log_alpha_grad_;
  nn::Adam<float> critic_opt_, actor_opt_, alpha_opt_;
  ReplayBuffer replay_;
  Rng policy_rng_, replay_rng_, explore_rng_;

  // Preallocated batch work space: no allocation per update after the first.
  Batch batch_;
  nn::MatrixF next_eps_, eps_;
  nn::MatrixF sa_, next_sa_, actor_sa_;  // concat(obs, action) inputs of the critics
  nn::MatrixF target_q_, dq1_, dq2_, grad_action_, grad_action2_, grad_actor_out_;
  nn::RowIndices rows1_, rows2_;  // the samples whose min(Q1, Q2) is Q1 (Q2)
  nn::VectorF grad_log_prob_;
  SquashedGaussian<float> dist_;
};

}  // namespace ntk_sac::sac
