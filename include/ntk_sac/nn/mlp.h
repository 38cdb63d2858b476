// Multi-layer perceptrons as pytorch_sac's utils.mlp builds them:
// Linear(in, h1) act Linear(h1, h2) act ... Linear(hk, out), named "0", "1", ... like
// torch.nn.Sequential, so checkpoints load with load_state_dict. With Fourier features (FFN), a
// FourierFeatures layer named "fourier" comes first and the MLP takes its outputs.
#pragma once

#include <string>
#include <vector>

#include "ntk_sac/nn/fourier.h"
#include "ntk_sac/nn/network.h"

namespace ntk_sac::nn {

enum class ActivationKind { kReLU, kTanh };

ActivationKind parse_activation(const std::string& name);  ///< "relu" or "tanh"; throws otherwise
std::string to_string(ActivationKind kind);

struct MlpSpec {
  int input_dim = 0;
  std::vector<int> hidden{1024, 1024};
  int output_dim = 1;
  ActivationKind activation = ActivationKind::kReLU;
  /// A LayerNorm after each hidden Linear (before the activation); off in pytorch_sac.
  bool layer_norm = false;
  FourierSpec fourier{};  ///< Fourier features before the first Linear; off by default
};

/// "1024,1024" -> {1024, 1024}; throws std::invalid_argument on anything else.
std::vector<int> parse_widths(const std::string& text);
std::string format_widths(const std::vector<int>& widths);

template <typename T>
Network<T> make_mlp(const MlpSpec& spec);

}  // namespace ntk_sac::nn
