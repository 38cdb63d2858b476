#include "ntk_sac/nn/mlp.h"

#include <algorithm>
#include <cstdint>
#include <sstream>
#include <stdexcept>

namespace ntk_sac::nn {

ActivationKind parse_activation(const std::string& name) {
  if (name == "relu") return ActivationKind::kReLU;
  if (name == "tanh") return ActivationKind::kTanh;
  throw std::invalid_argument("unknown activation '" + name + "' (expected relu or tanh)");
}

std::string to_string(ActivationKind kind) {
  return kind == ActivationKind::kReLU ? "relu" : "tanh";
}

std::vector<int> parse_widths(const std::string& text) {
  std::vector<int> widths;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    std::size_t used = 0;
    int w = 0;
    try {
      w = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || w <= 0)
      throw std::invalid_argument("bad layer widths '" + text +
                                  "' (expected positive integers like 1024,1024)");
    widths.push_back(w);
  }
  if (widths.empty()) throw std::invalid_argument("no layer widths in '" + text + "'");
  return widths;
}

std::string format_widths(const std::vector<int>& widths) {
  std::string s;
  for (std::size_t i = 0; i < widths.size(); ++i) s += (i ? "," : "") + std::to_string(widths[i]);
  return s;
}

std::uint64_t mlp_parameters(const MlpSpec& spec) {
  // Widths are ints, so each layer's (in + 1) * out < 2^63; the sum saturates.
  std::uint64_t total = 0;
  auto add = [&](std::uint64_t n) { total = n > UINT64_MAX - total ? UINT64_MAX : total + n; };
  std::uint64_t in = std::uint64_t(std::max(spec.input_dim, 0));
  if (spec.fourier.enabled()) {
    const auto w = std::uint64_t(std::max(spec.fourier.width, 0));
    add((in + 1) * w);
    in = w;
  }
  for (int width : spec.hidden) {
    const auto w = std::uint64_t(std::max(width, 0));
    add((in + 1) * w + (spec.layer_norm ? 2 * w : 0));
    in = w;
  }
  add((in + 1) * std::uint64_t(std::max(spec.output_dim, 0)));
  return total;
}

void check_mlp_spec(const MlpSpec& spec) {
  if (spec.input_dim <= 0 || spec.output_dim <= 0)
    throw std::invalid_argument("make_mlp: input and output sizes must be positive");
  if (spec.hidden.size() > std::size_t(kMaxMlpHiddenLayers))
    throw std::invalid_argument("make_mlp: " + std::to_string(spec.hidden.size()) +
                                " hidden layers, more than the limit of " +
                                std::to_string(kMaxMlpHiddenLayers));
  for (int width : spec.hidden)
    if (width <= 0) throw std::invalid_argument("make_mlp: hidden widths must be positive");
  const std::uint64_t n = mlp_parameters(spec);
  if (n > kMaxMlpParameters) {
    // Parameters and gradients in float, the least a network of them needs.
    std::ostringstream gib;
    gib.precision(3);
    gib << double(n) * 2 * sizeof(float) / double(1ull << 30);
    throw std::invalid_argument("make_mlp: " + std::to_string(spec.input_dim) + " -> " +
                                format_widths(spec.hidden) + " -> " +
                                std::to_string(spec.output_dim) + " has " + std::to_string(n) +
                                " parameters (~" + gib.str() +
                                " GiB of float parameters and gradients), more than the limit "
                                "of " +
                                std::to_string(kMaxMlpParameters) + " per network");
  }
}

template <typename T>
Network<T> make_mlp(const MlpSpec& spec) {
  check_mlp_spec(spec);
  // All layers first, then one allocation of the parameter buffer (Network::add of a list).
  std::vector<std::unique_ptr<Layer<T>>> layers;
  std::vector<std::string> names;
  int in = spec.input_dim;
  if (spec.fourier.enabled()) {
    layers.push_back(std::make_unique<FourierFeatures<T>>(
        in, spec.fourier.width, spec.fourier.scale, spec.fourier.kind == FeatureKind::kRff));
    names.push_back("fourier");
    in = spec.fourier.width;
  }
  // The MLP's layers are numbered from 0 after the Fourier features, as FFN's Q1 and trunk.
  const std::size_t first = layers.size();
  auto add = [&](auto layer) {
    names.push_back(std::to_string(layers.size() - first));
    layers.push_back(std::move(layer));
  };
  for (int width : spec.hidden) {
    add(std::make_unique<Linear<T>>(in, width));
    if (spec.layer_norm) add(std::make_unique<LayerNorm<T>>(width));
    if (spec.activation == ActivationKind::kReLU)
      add(std::make_unique<ReLU<T>>(width));
    else
      add(std::make_unique<Tanh<T>>(width));
    in = width;
  }
  add(std::make_unique<Linear<T>>(in, spec.output_dim));
  Network<T> net;
  net.add(std::move(layers), std::move(names));
  return net;
}

template Network<float> make_mlp<float>(const MlpSpec&);
template Network<double> make_mlp<double>(const MlpSpec&);

}  // namespace ntk_sac::nn
