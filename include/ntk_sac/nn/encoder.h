// The pixel encoder of SAC-AE and DrQ (pytorch_sac_ae's encoder.py): 3x3 convolutions with 32
// filters, strides 2, 1, 1, 1, each followed by ReLU, then Linear to 50 features, LayerNorm and
// tanh. Its parameters are named as SAC-AE's PixelEncoder (convs.0-3, fc, ln), so a checkpoint of
// it loads into that module with load_state_dict. Pixels go in scaled to [0, 1] (obs / 255).
#pragma once

#include <vector>

#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/network.h"

namespace ntk_sac::nn {

struct PixelEncoderSpec {
  ImageShape input{9, 84, 84};  ///< frame_stack 3 of RGB
  int filters = 32;
  int kernel = 3;
  std::vector<int> strides{2, 1, 1, 1};  ///< one convolution each
  int feature_dim = 50;
};

template <typename T>
Network<T> make_pixel_encoder(const PixelEncoderSpec& spec);

}  // namespace ntk_sac::nn
