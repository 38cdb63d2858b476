// Multi-layer perceptrons as pytorch_sac's utils.mlp builds them:
// Linear(in, h1) act Linear(h1, h2) act ... Linear(hk, out), named "0", "1", ... like
// torch.nn.Sequential, so checkpoints load with load_state_dict. With Fourier features (FFN), a
// FourierFeatures layer named "fourier" comes first and the MLP takes its outputs.
#pragma once

#include <cstdint>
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

/// Bounds of make_mlp, so that a mistyped width or a hostile checkpoint's metadata is an error
/// naming the estimate, not an allocation that fails or takes the machine's memory: at most
/// kMaxMlpHiddenLayers hidden layers and kMaxMlpParameters parameters per network (2^26, 256 MiB
/// of float parameters; the paper's 1024x1024 critic head has about 1.1 million).
inline constexpr int kMaxMlpHiddenLayers = 64;
inline constexpr std::uint64_t kMaxMlpParameters = std::uint64_t(1) << 26;

/// Parameters of one network of `spec` (exact; computed without overflow for any int widths).
std::uint64_t mlp_parameters(const MlpSpec& spec);
/// Throws std::invalid_argument naming the problem if make_mlp would refuse `spec`.
void check_mlp_spec(const MlpSpec& spec);

/// The network of `spec`, its buffers allocated once; std::invalid_argument beyond the bounds.
template <typename T>
Network<T> make_mlp(const MlpSpec& spec);

}  // namespace ntk_sac::nn
