#include "conv_onednn.h"

#include <omp.h>

#include <algorithm>
#include <stdexcept>

#include "ntk_sac/nn/blas.h"

namespace ntk_sac::nn::detail {
namespace {

using dnnl::memory;
using Tag = memory::format_tag;

const dnnl::engine& cpu_engine() {
  static const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

const dnnl::stream& cpu_stream() {
  static const dnnl::stream stream(cpu_engine());
  return stream;
}

void set_handle(const memory& m, const void* data) {
  // oneDNN only reads a source through it; the handle type is not const.
  if (dnnl_memory_set_data_handle(m.get(), const_cast<void*>(data)) != dnnl_success)
    throw std::runtime_error("oneDNN: cannot set a memory's data");
}

// The three primitives of a convolution family (convolution or deconvolution).
template <typename Forward, typename Data, typename Weights>
void make_primitives(dnnl::algorithm algorithm, const memory::desc& src,
                     const memory::desc& weights, const memory::desc& bias, const memory::desc& dst,
                     const memory::dims& strides, const memory::dims& padding_l,
                     const memory::dims& padding_r, typename Forward::primitive_desc& fwd,
                     typename Data::primitive_desc& data, typename Weights::primitive_desc& wei) {
  dnnl::primitive_attr attr;
  attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
  const auto& engine = cpu_engine();
  fwd = typename Forward::primitive_desc(
      typename Forward::desc(dnnl::prop_kind::forward_training, algorithm, src, weights, bias, dst,
                             strides, padding_l, padding_r),
      attr, engine);
  data = typename Data::primitive_desc(
      typename Data::desc(algorithm, src, weights, dst, strides, padding_l, padding_r), attr,
      engine, fwd);
  wei = typename Weights::primitive_desc(
      typename Weights::desc(algorithm, src, weights, bias, dst, strides, padding_l, padding_r),
      attr, engine, fwd);
}

}  // namespace

void OneDnnConvolution::setup_port(Port& port, const memory::desc& user, const memory::desc& inner,
                                   std::vector<float>& buffer) {
  const auto& engine = cpu_engine();
  port.user = memory(user, engine, DNNL_MEMORY_NONE);
  port.inner = memory();
  if (inner == user) return;
  port.inner = memory(inner, engine, buffer.data());
  port.to_inner = dnnl::reorder(port.user, port.inner);
  port.to_user = dnnl::reorder(port.inner, port.user);
}

namespace {
// oneDNN runs its kernels on OpenMP's default team: for the length of a call that is the
// package's thread count (nn::set_num_threads), put back after. Set for the whole process it
// made the state agents' updates allocate (gtest FourierCritic.NoAllocationInAnUpdateAfterWarmUp).
class PackageThreads {
 public:
  PackageThreads() : saved_(omp_get_max_threads()) {
    if (saved_ != num_threads()) omp_set_num_threads(num_threads());
  }
  ~PackageThreads() {
    if (saved_ != num_threads()) omp_set_num_threads(saved_);
  }
  PackageThreads(const PackageThreads&) = delete;
  PackageThreads& operator=(const PackageThreads&) = delete;

 private:
  int saved_;
};
}  // namespace

void OneDnnConvolution::prepare(int rows) {
  const int threads = num_threads();  // oneDNN's kernels are planned for these
  const PackageThreads team;
  if (rows == rows_ && threads == threads_) return;
  const auto f32 = memory::data_type::f32;
  const auto& engine = cpu_engine();
  // The caller's layouts; the primitives choose their own (any layout fixed for them sends some
  // to oneDNN's reference kernels), and the ports reorder where the two differ.
  auto activation = [&](ImageShape s, ActivationLayout layout, bool user) {
    const Tag tag = !user                                  ? Tag::any
                    : layout == ActivationLayout::kBlocked ? Tag::nChw16c
                                                           : Tag::nchw;
    return memory::desc({rows, s.channels, s.height, s.width}, f32, tag);
  };
  // oneDNN's weights are (out, in, k, k) for both; PyTorch's ConvTranspose2d stores (in, out).
  const memory::dims weight_dims{g_.out.channels, g_.in.channels, g_.kernel, g_.kernel};
  const memory::desc user_weights(weight_dims, f32, g_.transposed ? Tag::iohw : Tag::oihw);
  const memory::desc any_weights(weight_dims, f32, Tag::any);
  const memory::desc bias({g_.out.channels}, f32, Tag::x);
  const memory::dims strides{g_.stride, g_.stride}, padding_l{0, 0};
  // No padding: oneDNN's size check rounds down as PyTorch does, which also covers the transposed
  // convolution's output padding (rows no input reaches; a negative padding would be exact but
  // sends it to the reference kernels).
  const memory::dims padding_r{0, 0};
  const auto src = activation(g_.in, g_.in_layout, false),
             dst = activation(g_.out, g_.out_layout, false);

  memory::desc fwd_src, fwd_dst, fwd_w, data_w, diff_w, data_dy, data_dx, wei_src, wei_dy;
  std::size_t scratch = 0;
  std::string names;
  auto collect = [&](const auto& fwd, const auto& data, const auto& wei) {
    fwd_src = fwd.src_desc();
    fwd_dst = fwd.dst_desc();
    fwd_w = fwd.weights_desc();
    data_w = data.weights_desc();
    data_dy = data.diff_dst_desc();
    data_dx = data.diff_src_desc();
    diff_w = wei.diff_weights_desc();
    wei_src = wei.src_desc();
    wei_dy = wei.diff_dst_desc();
    scratch = std::max({fwd.scratchpad_desc().get_size(), data.scratchpad_desc().get_size(),
                        wei.scratchpad_desc().get_size()});
    names =
        std::string(fwd.impl_info_str()) + ", " + data.impl_info_str() + ", " + wei.impl_info_str();
  };
  if (g_.transposed) {
    dnnl::deconvolution_forward::primitive_desc fwd;
    dnnl::deconvolution_backward_data::primitive_desc data;
    dnnl::deconvolution_backward_weights::primitive_desc wei;
    make_primitives<dnnl::deconvolution_forward, dnnl::deconvolution_backward_data,
                    dnnl::deconvolution_backward_weights>(dnnl::algorithm::deconvolution_direct,
                                                          src, any_weights, bias, dst, strides,
                                                          padding_l, padding_r, fwd, data, wei);
    collect(fwd, data, wei);
    forward_ = dnnl::deconvolution_forward(fwd);
    backward_data_ = dnnl::deconvolution_backward_data(data);
    backward_weights_ = dnnl::deconvolution_backward_weights(wei);
  } else {
    dnnl::convolution_forward::primitive_desc fwd;
    dnnl::convolution_backward_data::primitive_desc data;
    dnnl::convolution_backward_weights::primitive_desc wei;
    make_primitives<dnnl::convolution_forward, dnnl::convolution_backward_data,
                    dnnl::convolution_backward_weights>(dnnl::algorithm::convolution_direct, src,
                                                        any_weights, bias, dst, strides, padding_l,
                                                        padding_r, fwd, data, wei);
    collect(fwd, data, wei);
    forward_ = dnnl::convolution_forward(fwd);
    backward_data_ = dnnl::convolution_backward_data(data);
    backward_weights_ = dnnl::convolution_backward_weights(wei);
  }
  implementations_ = names;
  const auto user_src = activation(g_.in, g_.in_layout, true),
             user_dst = activation(g_.out, g_.out_layout, true);
  auto inner_floats = [](const memory::desc& user, std::initializer_list<memory::desc> inner) {
    std::size_t bytes = 0;
    for (const auto& d : inner)
      if (d != user) bytes = std::max(bytes, d.get_size());
    return bytes / sizeof(float);
  };
  in_buffer_.resize(inner_floats(user_src, {fwd_src, data_dx, wei_src}));
  out_buffer_.resize(inner_floats(user_dst, {fwd_dst, data_dy, wei_dy}));
  setup_port(src_, user_src, fwd_src, in_buffer_);
  setup_port(diff_src_, user_src, data_dx, in_buffer_);
  setup_port(weights_src_, user_src, wei_src, in_buffer_);
  setup_port(dst_, user_dst, fwd_dst, out_buffer_);
  setup_port(data_diff_dst_, user_dst, data_dy, out_buffer_);
  setup_port(weights_diff_dst_, user_dst, wei_dy, out_buffer_);
  diff_dst_shared_ = data_dy != user_dst && data_dy == wei_dy;

  user_weights_ = memory(user_weights, engine, DNNL_MEMORY_NONE);
  auto weights_port = [&](const memory::desc& inner, memory& m, dnnl::reorder& r,
                          std::vector<float>& buffer) {
    buffer.resize(inner == user_weights ? 0 : inner.get_size() / sizeof(float));
    m = buffer.empty() ? memory() : memory(inner, engine, buffer.data());
    r = buffer.empty() ? dnnl::reorder() : dnnl::reorder(user_weights_, m);
  };
  weights_port(fwd_w, forward_weights_, to_forward_weights_, forward_weights_buffer_);
  weights_port(data_w, data_weights_, to_data_weights_, data_weights_buffer_);
  user_diff_weights_.resize(user_weights.get_size() / sizeof(float));
  user_diff_bias_.resize(std::size_t(g_.out.channels));
  const memory user_diff(user_weights, engine, user_diff_weights_.data());
  diff_weights_buffer_.resize(diff_w == user_weights ? 0 : diff_w.get_size() / sizeof(float));
  diff_weights_ = diff_weights_buffer_.empty()
                      ? user_diff
                      : memory(diff_w, engine, diff_weights_buffer_.data());
  from_diff_weights_ =
      diff_weights_buffer_.empty() ? dnnl::reorder() : dnnl::reorder(diff_weights_, user_diff);
  diff_weights_user_ = user_diff;
  user_bias_ = memory(bias, engine, DNNL_MEMORY_NONE);
  diff_bias_ = memory(bias, engine, user_diff_bias_.data());
  scratchpad_buffer_.resize(scratch);
  scratchpad_ = memory({{memory::dim(scratch)}, memory::data_type::u8, Tag::x}, engine,
                       scratchpad_buffer_.data());
  rows_ = rows;
  threads_ = threads;
}

void OneDnnConvolution::run(const dnnl::primitive& p, std::initializer_list<dnnl_exec_arg_t> args) {
  // The C call: the C++ one builds an argument map (allocations) at every call.
  const PackageThreads team;
  if (dnnl_primitive_execute(p.get(), cpu_stream().get(), int(args.size()), args.begin()) !=
      dnnl_success)
    throw std::runtime_error("oneDNN: a convolution primitive failed to execute");
}

dnnl_memory_t OneDnnConvolution::read(Port& port, const float* data) {
  set_handle(port.user, data);
  if (!port.inner) return port.user.get();
  run(port.to_inner, {{DNNL_ARG_FROM, port.user.get()}, {DNNL_ARG_TO, port.inner.get()}});
  return port.inner.get();
}

dnnl_memory_t OneDnnConvolution::write_target(Port& port, float* data) {
  set_handle(port.user, data);
  return port.inner ? port.inner.get() : port.user.get();
}

void OneDnnConvolution::finish_write(Port& port) {
  if (port.inner)
    run(port.to_user, {{DNNL_ARG_FROM, port.inner.get()}, {DNNL_ARG_TO, port.user.get()}});
}

dnnl_memory_t OneDnnConvolution::weights_for(memory& inner, dnnl::reorder& reorder,
                                             const float* weights) {
  set_handle(user_weights_, weights);
  if (!inner) return user_weights_.get();
  run(reorder, {{DNNL_ARG_FROM, user_weights_.get()}, {DNNL_ARG_TO, inner.get()}});
  return inner.get();
}

void OneDnnConvolution::forward(int rows, const float* src, const float* weights, const float* bias,
                                float* dst) {
  prepare(rows);
  const dnnl_memory_t w = weights_for(forward_weights_, to_forward_weights_, weights);
  set_handle(user_bias_, bias);
  run(forward_, {{DNNL_ARG_SRC, read(src_, src)},
                 {DNNL_ARG_WEIGHTS, w},
                 {DNNL_ARG_BIAS, user_bias_.get()},
                 {DNNL_ARG_DST, write_target(dst_, dst)},
                 {DNNL_ARG_SCRATCHPAD, scratchpad_.get()}});
  finish_write(dst_);
}

void OneDnnConvolution::backward(int rows, const float* src, const float* diff_dst,
                                 const float* weights, float* diff_weights, float* diff_bias,
                                 bool accumulate, float* diff_src) {
  prepare(rows);
  if (diff_weights) {
    run(backward_weights_, {{DNNL_ARG_SRC, read(weights_src_, src)},
                            {DNNL_ARG_DIFF_DST, read(weights_diff_dst_, diff_dst)},
                            {DNNL_ARG_DIFF_WEIGHTS, diff_weights_.get()},
                            {DNNL_ARG_DIFF_BIAS, diff_bias_.get()},
                            {DNNL_ARG_SCRATCHPAD, scratchpad_.get()}});
    if (from_diff_weights_)
      run(from_diff_weights_,
          {{DNNL_ARG_FROM, diff_weights_.get()}, {DNNL_ARG_TO, diff_weights_user_.get()}});
    const std::size_t n = user_diff_weights_.size(), c = user_diff_bias_.size();
    for (std::size_t i = 0; i < n; ++i)
      diff_weights[i] =
          accumulate ? diff_weights[i] + user_diff_weights_[i] : user_diff_weights_[i];
    for (std::size_t i = 0; i < c; ++i)
      diff_bias[i] = accumulate ? diff_bias[i] + user_diff_bias_[i] : user_diff_bias_[i];
  }
  if (!diff_src) return;
  dnnl_memory_t dy = diff_weights && diff_dst_shared_ ? data_diff_dst_.inner.get()
                                                      : read(data_diff_dst_, diff_dst);
  run(backward_data_, {{DNNL_ARG_DIFF_DST, dy},
                       {DNNL_ARG_WEIGHTS, weights_for(data_weights_, to_data_weights_, weights)},
                       {DNNL_ARG_DIFF_SRC, write_target(diff_src_, diff_src)},
                       {DNNL_ARG_SCRATCHPAD, scratchpad_.get()}});
  finish_write(diff_src_);
}

std::string OneDnnConvolution::implementations(int rows) {
  prepare(rows);
  return implementations_;
}

}  // namespace ntk_sac::nn::detail
