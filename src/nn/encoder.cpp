#include "ntk_sac/nn/encoder.h"

#include <stdexcept>
#include <string>
#include <type_traits>

namespace ntk_sac::nn {

template <typename T>
Network<T> make_pixel_encoder(const PixelEncoderSpec& spec) {
  if (spec.strides.empty() || spec.feature_dim < 1)
    throw std::invalid_argument("make_pixel_encoder: needs a convolution and a feature size >= 1");
  Network<T> net;
  ImageShape shape = spec.input;
  const std::size_t n = spec.strides.size();
  // oneDNN's convolutions (float) keep their blocked images between each other (a ReLU between).
  const bool block = std::is_same_v<T, float> && spec.filters % 16 == 0;
  for (std::size_t i = 0; i < n; ++i) {
    auto conv = std::make_unique<Conv2d<T>>(shape, spec.filters, spec.kernel, spec.strides[i]);
    if (block)
      conv->set_layouts(i > 0 ? ActivationLayout::kBlocked : ActivationLayout::kPyTorch,
                        i + 1 < n ? ActivationLayout::kBlocked : ActivationLayout::kPyTorch);
    shape = conv->output_shape();
    const std::string name = "convs." + std::to_string(i);
    net.add(std::move(conv), name);
    net.add(std::make_unique<ReLU<T>>(shape.size()), name + ".relu");
  }
  net.add(std::make_unique<Linear<T>>(shape.size(), spec.feature_dim), "fc");
  net.add(std::make_unique<LayerNorm<T>>(spec.feature_dim), "ln");
  net.add(std::make_unique<Tanh<T>>(spec.feature_dim), "tanh");
  return net;
}

template Network<float> make_pixel_encoder<float>(const PixelEncoderSpec&);
template Network<double> make_pixel_encoder<double>(const PixelEncoderSpec&);

}  // namespace ntk_sac::nn
