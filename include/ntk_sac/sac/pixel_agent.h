// Pixel SAC as SAC+AE (Yarats et al. 2021, "Improving sample efficiency in model-free
// reinforcement learning from images"; the pytorch_sac_ae code base, sac_ae.py), batched:
//   critic:  encoder (4 convs -> fc 50 -> LayerNorm -> tanh), then Q1, Q2 on concat(h, action);
//            the critic's loss trains the encoder (one Adam over encoder, Q1, Q2)
//   actor:   its own encoder whose convolutions ARE the critic's (one parameter buffer), its own
//            fc and LayerNorm on the detached conv features, trunk -> [mu | log_std]
//   target:  a copy of the critic with its own encoder; Q heads follow at critic_tau, the encoder
//            at encoder_tau, every critic_target_update_frequency steps
//   decoder: fc -> 32x35x35, transposed convs back to the frame stack; loss MSE(rec, 5-bit
//            dequantised obs - 0.5) + decoder_latent_lambda * mean(|h|^2 / 2), stepping the critic
//            encoder's own Adam and the decoder's Adam (weight decay decoder_weight_decay)
// update(step) is SacAeAgent.update: critic; actor and alpha every actor_update_frequency steps;
// targets every critic_target_update_frequency steps; decoder every decoder_update_frequency
// steps. Frames are stored once each (FrameReplayBuffer); observations are frame stacks as floats
// in [0, 1] (SAC-AE's obs / 255). Checkpoint names are pytorch_sac_ae's modules (docs/sac.md).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ntk_sac/nn/encoder.h"
#include "ntk_sac/nn/optim.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/agent.h"
#include "ntk_sac/sac/frame_replay_buffer.h"
#include "ntk_sac/sac/random.h"
#include "ntk_sac/sac/squashed_gaussian.h"

namespace ntk_sac::sac {

struct PixelUpdateStats : UpdateStats {
  double reconstruction_loss = 0;  ///< MSE(rec, target)
  double latent_loss = 0;          ///< mean(|h|^2 / 2), before decoder_latent_lambda
  bool decoder_updated = false;
};

class PixelSacAgent {
 public:
  PixelSacAgent(int action_dim, const PixelSacConfig& config, std::uint64_t seed);
  PixelSacAgent(const PixelSacAgent&) = delete;
  PixelSacAgent& operator=(const PixelSacAgent&) = delete;

  int action_dim() const { return action_dim_; }
  int observation_size() const { return config_.observation().size(); }
  const PixelSacConfig& config() const { return config_; }

  /// Policy action for one frame stack (observation_size() floats in [0, 1]).
  void act(const float* obs, bool deterministic, float* action);
  /// Uniform in [-1, 1] while step < init_steps, else a sample.
  void explore(const float* obs, std::int64_t step, float* action);
  FrameReplayBuffer& replay() { return replay_; }
  const FrameReplayBuffer& replay() const { return replay_; }
  /// One SAC+AE update on a sampled batch; false (nothing done) while step < init_steps.
  bool update(std::int64_t step, PixelUpdateStats* stats = nullptr);

  // ---- Pieces of an update on a given batch and noise (tests, tools) ---------------------------
  /// `dequantise` (B x observation_size(), U(0, 1)) is the decoder target's noise.
  void update_on(const Batch& batch, const nn::MatrixF& next_eps, const nn::MatrixF& eps,
                 const nn::MatrixF& dequantise, std::int64_t step, PixelUpdateStats& stats);
  /// The critic's regression target y (B x 1) from the actor and the target critic on next_obs.
  const nn::MatrixF& compute_critic_target(const Batch& batch, const nn::MatrixF& next_eps);
  /// d(critic loss)/d(encoder, Q1, Q2) into critic_gradients() against the last target.
  void compute_critic_gradients(const Batch& batch, UpdateStats& stats);
  /// d(actor loss)/d(actor fc, ln, trunk) into actor_gradients(), and stats.alpha_grad.
  void compute_actor_gradients(const Batch& batch, const nn::MatrixF& eps, UpdateStats& stats);
  /// d(reconstruction + latent loss)/d(decoder) into decoder_gradients() and /d(encoder) into
  /// the encoder's part of critic_gradients(). `features_ready`: the critic's encoder last ran on
  /// batch.obs with its current weights (compute_actor_gradients since the last critic step), so
  /// its activations are used instead of a second forward pass.
  void compute_decoder_gradients(const Batch& batch, const nn::MatrixF& dequantise,
                                 bool features_ready, PixelUpdateStats& stats);
  void soft_update_target();

  /// Critic: encoder convs, encoder fc/ln, Q1, Q2 in one buffer (encoder first).
  nn::VectorMap<float> critic_parameters() { return critic_group_.parameters(); }
  nn::VectorMap<float> critic_gradients() { return critic_group_.gradients(); }
  std::size_t encoder_parameters() const { return encoder_size_; }
  std::size_t conv_parameters() const { return critic_convs_.num_parameters(); }
  nn::VectorMap<float> target_parameters() { return target_group_.parameters(); }
  /// Actor: encoder fc/ln, trunk (its convolutions are the critic's: actor_conv_parameters()).
  nn::VectorMap<float> actor_parameters() { return actor_group_.parameters(); }
  nn::VectorMap<float> actor_gradients() { return actor_group_.gradients(); }
  nn::VectorMap<float> actor_conv_parameters() { return actor_convs_.parameters(); }
  nn::VectorMap<float> decoder_parameters() { return decoder_.parameters(); }
  nn::VectorMap<float> decoder_gradients() { return decoder_.gradients(); }
  bool has_decoder() const { return config_.decoder; }
  float log_alpha() const { return log_alpha_[0]; }
  double alpha() const { return std::exp(double(log_alpha_[0])); }
  double target_entropy() const { return -double(action_dim_); }

  /// Networks under pytorch_sac_ae's names (critic.encoder.convs.0.weight,
  /// critic.Q1.trunk.0.weight, critic_target.*, actor.encoder.*, actor.trunk.*, decoder.fc.weight,
  /// decoder.deconvs.N.*), log_alpha, the optimisers' moments, and metadata describing the
  /// architecture.
  void save(nn::SafeTensors& st) const;
  /// Reads what save() wrote; a CheckpointError naming the source and the mismatch when it is a
  /// state-SAC file or has another frame stack, image size, action size or architecture.
  void load(const nn::SafeTensors& st);

  // ---- The critic alone: a pretrained critic (ntk_sac pretrain on a pixel bag) to start from --
  /// The critic as pytorch_sac_ae's Critic state_dict (encoder.convs.N.*, encoder.fc.*,
  /// encoder.ln.*, Q1.trunk.*, Q2.trunk.*) with metadata format ntk_sac.pixel_critic and the
  /// architecture (pixel_critic_metadata()).
  void save_critic(nn::SafeTensors& st) const;
  /// Starts from a critic file: the critic, the target critic (a copy, as critic_target's
  /// load_state_dict) and the actor's tied convolutions take its values; the actor's own fc, ln
  /// and trunk stay. A CheckpointError naming the source when it is a state critic, a whole
  /// agent, or of another frame stack, image size, action size or architecture.
  void load_critic(const nn::SafeTensors& st);
  /// The metadata a pixel critic file of this architecture carries.
  std::map<std::string, std::string> pixel_critic_metadata() const;

 private:
  void encode_target_inputs(const Batch& batch, const nn::MatrixF& next_eps);
  std::map<std::string, std::string> metadata() const;

  int action_dim_;
  PixelSacConfig config_;
  // Critic, target and actor networks; groups give each one buffer (see above).
  nn::Network<float> critic_convs_, critic_head_, q1_, q2_;
  nn::Network<float> target_convs_, target_head_, target_q1_, target_q2_;
  nn::Network<float> actor_convs_, actor_head_, actor_trunk_;
  nn::Network<float> act_convs_, act_head_, act_trunk_;  // batch-1 twins for act()
  nn::Network<float> decoder_;
  nn::ParameterGroup<float> critic_group_, target_group_, actor_group_;
  nn::VectorF actor_conv_grads_, act_grads_[3];  // never read: the tied copies' gradient space
  std::size_t encoder_size_ = 0;
  nn::VectorF log_alpha_, log_alpha_grad_;
  nn::Adam<float> critic_opt_, actor_opt_, alpha_opt_, encoder_opt_, decoder_opt_;
  FrameReplayBuffer replay_;
  Rng policy_rng_, replay_rng_, explore_rng_;

  // Batch work space, sized once.
  Batch batch_;
  nn::MatrixF next_eps_, eps_, dequantise_;
  nn::MatrixF sa_, target_q_, dq1_, dq2_, grad_action_, grad_action2_, grad_actor_out_;
  nn::MatrixF grad_h_, rec_grad_;
  nn::MatrixF act_obs_, act_eps_;
  nn::RowIndices rows1_, rows2_;
  nn::VectorF grad_log_prob_;
  SquashedGaussian<float> dist_, act_dist_;
};

}  // namespace ntk_sac::sac
