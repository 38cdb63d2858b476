// pytorch_sac's DiagGaussianActor: an MLP `trunk` obs -> [mu | raw] (2|A|), with the squashed
// Gaussian of squashed_gaussian.h on top. Checkpoint names trunk.0.weight, ... as the module
// (FFN's actor: trunk.fourier.linear.* for its actor_rff.linear.*, then trunk.0.weight, ...).
#pragma once

#include <random>
#include <string>
#include <vector>

#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/nn/network.h"
#include "ntk_sac/nn/safetensors.h"
#include "ntk_sac/sac/random.h"

namespace ntk_sac::sac {

struct ActorSpec {
  int obs_dim = 0;
  int action_dim = 0;
  std::vector<int> hidden{1024, 1024};
  nn::ActivationKind activation = nn::ActivationKind::kReLU;
  nn::FourierSpec features{};  ///< Fourier features on obs before the hidden layers (FFN)
  float log_std_min = -5, log_std_max = 2;
  nn::MlpSpec mlp() const;
};

class Actor {
 public:
  explicit Actor(const ActorSpec& spec);
  const ActorSpec& spec() const { return spec_; }
  nn::Network<float>& trunk() { return trunk_; }
  const nn::Network<float>& trunk() const { return trunk_; }
  void initialize(std::mt19937_64& rng) { trunk_.initialize(nn::Init::kOrthogonal, rng); }

  /// The action for one observation: tanh(mu) when deterministic, else a sample (noise from
  /// `rng`). Uses its own per-layer vectors, so it never disturbs (or reallocates) the batch
  /// activations of training, and allocates nothing after the first call.
  void act(const float* obs, bool deterministic, Rng& rng, float* action);

  void add_to(nn::SafeTensors& st, const std::string& prefix = {}) const;
  void read_from(const nn::SafeTensors& st, const std::string& prefix = {});

 private:
  ActorSpec spec_;
  nn::Network<float> trunk_;
  std::vector<nn::VectorF> row_;  // one-observation activations, per layer
  nn::VectorF eps_;
};

}  // namespace ntk_sac::sac
