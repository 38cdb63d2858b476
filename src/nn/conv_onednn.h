// oneDNN's convolution primitives behind Conv2d<float> and ConvTranspose2d<float> (private to
// the nn library). Everything is created once per batch size and thread count, then reused, so
// an update only executes primitives: scratchpads are ours, weights are reordered from PyTorch's
// layout into the primitive's each call (they are small), activations stay where the caller has
// them unless the primitive wants another layout, in which case they pass through one buffer.
#pragma once

#include <oneapi/dnnl/dnnl.hpp>
#include <string>
#include <vector>

#include "ntk_sac/nn/conv.h"

namespace ntk_sac::nn::detail {

struct ConvGeometry {
  bool transposed = false;  // ConvTranspose2d: weight [in, out, k, k]
  ImageShape in, out;
  int kernel = 3, stride = 1;
  ActivationLayout in_layout = ActivationLayout::kPyTorch, out_layout = ActivationLayout::kPyTorch;
};

class OneDnnConvolution {
 public:
  explicit OneDnnConvolution(const ConvGeometry& geometry) : g_(geometry) {}
  void forward(int rows, const float* src, const float* weights, const float* bias, float* dst);
  /// dL/d(weights, bias) in PyTorch's layout unless diff_weights is null (added to what is there
  /// if `accumulate`), then dL/d(src) into diff_src (overwritten) unless it is null.
  void backward(int rows, const float* src, const float* diff_dst, const float* weights,
                float* diff_weights, float* diff_bias, bool accumulate, float* diff_src);
  /// The implementations oneDNN chose (forward, backward data, backward weights).
  std::string implementations(int rows);

 private:
  // One activation of the layer: what the caller passes (`user`) and what the primitives use.
  struct Port {
    dnnl::memory user, inner;  // inner: only when the layouts differ (in in_buffer_/out_buffer_)
    dnnl::reorder to_inner, to_user;
  };
  void prepare(int rows);
  void setup_port(Port& port, const dnnl::memory::desc& user, const dnnl::memory::desc& inner,
                  std::vector<float>& buffer);
  // The memory the primitive reads for `data`, reordered in if needed.
  dnnl_memory_t read(Port& port, const float* data);
  dnnl_memory_t write_target(Port& port, float* data);  // then finish_write
  void finish_write(Port& port);
  dnnl_memory_t weights_for(dnnl::memory& inner, dnnl::reorder& reorder, const float* weights);
  void run(const dnnl::primitive& p, std::initializer_list<dnnl_exec_arg_t> args);

  ConvGeometry g_;
  int rows_ = 0, threads_ = 0;
  dnnl::primitive forward_, backward_data_, backward_weights_;
  // Forward's source and destination, backward data's and backward weights' activations.
  Port src_, dst_, data_diff_dst_, diff_src_, weights_src_, weights_diff_dst_;
  // The ports of the input's shape (src_, diff_src_, weights_src_) take turns in one buffer, those
  // of the output's in another: no primitive uses two ports of one shape.
  std::vector<float> in_buffer_, out_buffer_;
  // Backward data reads diff_dst in the layout backward weights has just reordered it to.
  bool diff_dst_shared_ = false;
  dnnl::memory user_weights_, user_bias_, diff_bias_, diff_weights_user_;
  dnnl::memory forward_weights_, data_weights_, diff_weights_;  // the primitives' layouts
  dnnl::reorder to_forward_weights_, to_data_weights_, from_diff_weights_;
  std::vector<float> forward_weights_buffer_, data_weights_buffer_, diff_weights_buffer_;
  std::vector<float> user_diff_weights_, user_diff_bias_;
  dnnl::memory scratchpad_;
  std::vector<std::uint8_t> scratchpad_buffer_;
  std::string implementations_;
};

}  // namespace ntk_sac::nn::detail
