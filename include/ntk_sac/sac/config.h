// Settings of the SAC agent and of a training run. Every default is pytorch_sac's
// (config/agent/sac.yaml, config/train.yaml). Names, help and checks: sac/settings.h.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/mlp.h"

namespace YAML {
class Node;
}

namespace ntk_sac::sac {

struct SacConfig {
  // Networks: actor and critic share widths and activation, as pytorch_sac's hidden_dim/depth.
  std::vector<int> hidden{1024, 1024};
  nn::ActivationKind activation = nn::ActivationKind::kReLU;
  double log_std_min = -5, log_std_max = 2;
  // Fourier features as the first layer (FFN, Yang et al. 2022; off in pytorch_sac). A scale of
  // NaN ("auto") is FFN's for the task (resolve_fourier_scales()); a width of 0 is FFN's 40 x the
  // layer's inputs.
  nn::FeatureKind critic_features = nn::FeatureKind::kNone;
  double fourier_scale = std::numeric_limits<double>::quiet_NaN();
  int fourier_width = 0;
  nn::FeatureKind actor_features = nn::FeatureKind::kNone;
  double actor_fourier_scale = std::numeric_limits<double>::quiet_NaN();  ///< NaN: fourier_scale
  int actor_fourier_width = 0;

  int batch_size = 1024;
  double discount = 0.99;
  double init_temperature = 0.1;
  bool learnable_temperature = true;
  /// Target entropy; NaN (the default) means -|A|.
  double target_entropy = std::numeric_limits<double>::quiet_NaN();
  double actor_lr = 1e-4, critic_lr = 1e-4, alpha_lr = 1e-4;
  double actor_beta1 = 0.9, actor_beta2 = 0.999;
  double critic_beta1 = 0.9, critic_beta2 = 0.999;
  double alpha_beta1 = 0.9, alpha_beta2 = 0.999;
  double critic_tau = 0.005;
  int actor_update_frequency = 1;
  int critic_target_update_frequency = 2;

  std::int64_t replay_capacity = 1000000;  ///< transitions
  std::int64_t num_seed_steps = 5000;      ///< uniform random actions, no updates

  /// With two or more GEMM threads, runs the two critics' passes concurrently, one thread each
  /// (one-thread GEMMs on two cores beat two-thread GEMMs at every width measured; docs/sac.md).
  /// No effect with one thread.
  bool parallel_critics = true;

  /// Throws std::invalid_argument naming the first bad setting.
  void validate() const;
};

/// Pixel SAC as SAC+AE (sac/pixel_agent.h): pytorch_sac_ae's train.py defaults, except the replay
/// capacity (see below).
struct PixelSacConfig {
  int image_size = 84;  ///< square RGB frames
  int frame_stack = 3;
  int filters = 32;
  std::vector<int> strides{2, 1, 1, 1};
  int feature_dim = 50;
  std::vector<int> hidden{1024, 1024};
  bool decoder = true;  ///< SAC+AE; false: pixel SAC without the decoder

  int batch_size = 128;
  double discount = 0.99;
  double init_temperature = 0.1;
  double actor_lr = 1e-3, actor_beta1 = 0.9;
  double critic_lr = 1e-3, critic_beta1 = 0.9;
  double encoder_lr = 1e-3, decoder_lr = 1e-3;
  double alpha_lr = 1e-4, alpha_beta1 = 0.5;
  double decoder_weight_decay = 1e-7, decoder_latent_lambda = 1e-6;
  double critic_tau = 0.01, encoder_tau = 0.05;
  int actor_update_frequency = 2, critic_target_update_frequency = 2, decoder_update_frequency = 1;
  double log_std_min = -10, log_std_max = 2;
  /// Frames kept (SAC-AE keeps 1e6 transitions of two 9x84x84 stacks; 1e5 single frames are 2 GB).
  std::int64_t replay_capacity = 100000;
  std::int64_t init_steps = 1000;  ///< uniform random actions, no updates before

  nn::ImageShape frame() const { return {3, image_size, image_size}; }
  nn::ImageShape observation() const { return {3 * frame_stack, image_size, image_size}; }
  /// Throws std::invalid_argument naming the first bad setting.
  void validate() const;
};

/// A training run (sac/training_loop.h): the agent and the loop around it.
struct TrainConfig {
  std::string task;
  /// 0 (auto): 1 for state runs, the task's PlaNet value for pixel runs (resolve_action_repeat()).
  int action_repeat = 0;
  std::int64_t steps = 1000000;
  std::uint64_t seed = 1;
  std::string out;
  std::string critic_init;  ///< pretrained double critic (safetensors), empty: random init
  std::int64_t eval_every = 10000;
  int eval_episodes = 10;
  std::int64_t checkpoint_every = 10000;
  bool checkpoint_replay = true;  ///< the replay buffer in checkpoint.safetensors (exact resume)
  std::int64_t log_every = 1000;
  std::int64_t ntk_every = 5000;  ///< updates between ntk.csv rows (sac/ntk_monitor.h); 0: none
  int ntk_probe = 64;             ///< transitions of the NTK probe
  double progress_seconds = 10;
  int threads = 0;  ///< 0: default_threads(sac)
  SacConfig sac;
  /// Train from frames of the task's camera with the pixel agent (`pixel`), not from the state.
  bool pixels = false;
  PixelSacConfig pixel;

  void validate() const;
  /// The pixel agent's settings: `pixel` with this run's discount and init_temperature.
  PixelSacConfig pixel_agent() const;
  int resolved_threads() const;
};

/// GEMM threads when none are asked for: 2 (with the critics on one each) for widths >= 256 on a
/// machine with two cores or more, else 1 (smaller products do not pay for the threads).
int default_threads(const SacConfig& sac);

/// Where task presets (tasks/<task>.yaml) are read from: $NTK_SAC_CONFIG_DIR, the source tree's
/// config/ or the installed one.
std::string config_directory();

/// YAML of every setting, each with its help as a comment (config.yaml of a run), and back. Unknown
/// keys and bad values are errors naming the key and its line.
std::string to_yaml(const TrainConfig& config);
TrainConfig train_config_from_yaml(const std::string& text);

}  // namespace ntk_sac::sac
