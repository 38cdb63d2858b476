#include "ntk_sac/nn/mlp.h"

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

template <typename T>
Network<T> make_mlp(const MlpSpec& spec) {
  if (spec.input_dim <= 0 || spec.output_dim <= 0)
    throw std::invalid_argument("make_mlp: input and output sizes must be positive");
  Network<T> net;
  int in = spec.input_dim;
  if (spec.fourier.enabled()) {
    net.add(std::make_unique<FourierFeatures<T>>(in, spec.fourier.width, spec.fourier.scale,
                                                 spec.fourier.kind == FeatureKind::kRff),
            "fourier");
    in = spec.fourier.width;
  }
  // The MLP's layers are numbered from 0 after the Fourier features, as FFN's Q1 and trunk.
  const int first = net.num_layers();
  auto add = [&](auto layer) {
    net.add(std::move(layer), std::to_string(net.num_layers() - first));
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
  return net;
}

template Network<float> make_mlp<float>(const MlpSpec&);
template Network<double> make_mlp<double>(const MlpSpec&);

}  // namespace ntk_sac::nn
