// A feed-forward network: a sequence of layers whose parameters live in one contiguous buffer
// and whose gradients live in another, so that theta + mu*U, optimiser steps, soft target
// updates and checkpoints are single vector operations. Several networks can share one buffer
// (ParameterGroup), e.g. the two heads of a double critic.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/layer.h"

namespace ntk_sac::nn {

/// v = 0, on the gemm threads for parameter-sized vectors.
template <typename T>
void set_zero(VectorMap<T> v) {
  parallel_blocks(v.size(), 1 << 16, [&](std::int64_t begin, std::int64_t count) {
    v.segment(begin, count).setZero();
  });
}

/// A parameter tensor of a network with its PyTorch-style name and its place in the buffer.
struct NamedParameter {
  std::string name;  ///< e.g. "0.weight" (prefix + layer name + "." + tensor name)
  std::vector<std::int64_t> shape;
  std::size_t offset = 0;  ///< index of its first element in parameters()
  std::size_t size = 0;
  bool frozen = false;  ///< never trained (ParameterShape::frozen)
};

template <typename T>
class Network {
 public:
  Network() = default;
  /// A deep copy with its own buffers (same values, zero gradients).
  Network(const Network& other);
  Network& operator=(const Network& other);
  Network(Network&&) noexcept = default;
  Network& operator=(Network&&) noexcept = default;

  /// Appends a layer; `name` defaults to its index (torch.nn.Sequential's naming). Reallocates
  /// the owned buffers, keeping the values of earlier layers: build before binding. If the
  /// allocation fails (std::bad_alloc), the network is left as it was.
  void add(std::unique_ptr<Layer<T>> layer, std::string name = {});
  /// Appends several layers with one reallocation (names as add's; empty or missing: index).
  void add(std::vector<std::unique_ptr<Layer<T>>> layers, std::vector<std::string> names = {});

  int num_layers() const { return static_cast<int>(layers_.size()); }
  Layer<T>& layer(int i) { return *layers_[i]; }
  const Layer<T>& layer(int i) const { return *layers_[i]; }
  const std::string& layer_name(int i) const { return names_[i]; }
  int in_features() const { return layers_.empty() ? 0 : layers_.front()->in_features(); }
  int out_features() const { return layers_.empty() ? 0 : layers_.back()->out_features(); }

  std::size_t num_parameters() const { return size_; }
  VectorMap<T> parameters() { return VectorMap<T>(params_, size_); }
  ConstVectorMap<T> parameters() const { return ConstVectorMap<T>(params_, size_); }
  VectorMap<T> gradients() { return VectorMap<T>(grads_, size_); }
  ConstVectorMap<T> gradients() const { return ConstVectorMap<T>(grads_, size_); }
  /// Moves parameters and gradients into external storage of num_parameters() elements each
  /// (current values are copied there). Used by ParameterGroup.
  void bind(T* params, T* grads);

  void initialize(Init scheme, std::mt19937_64& rng);
  void zero_grad() { set_zero(gradients()); }
  /// Zeroes the entries of a parameter-sized vector that belong to frozen parameters: a random
  /// direction U of the pretraining surrogate then spans only what is trained.
  void zero_frozen(Vector<T>& v) const;

  /// Forward pass of a batch (B x in_features); returns the B x out_features output. Keeps every
  /// layer's input for backward(). Buffers are reused: no allocation while B stays the same.
  const Matrix<T>& forward(const Matrix<T>& x);
  /// The same output for a pass that is never backpropagated (a target network, acting): keeps
  /// no input copy and runs ReLU and Tanh over their input in place, so it holds one activation
  /// per other layer. backward() and input_gradient_of_rows() then refuse until the next forward.
  const Matrix<T>& infer(const Matrix<T>& x);
  /// Backward pass from dL/d(output) (B x out_features, one row per sample: per-sample weights
  /// are just its rows). Adds dL/d(theta) to gradients() when `param_grads` (writes it over them
  /// when not `accumulate`: no zero_grad() needed, one pass over the buffer less); computes
  /// dL/d(input) (input_gradient()) when `input_grad`.
  void backward(const Matrix<T>& grad_output, bool param_grads = true, bool input_grad = false,
                bool accumulate = true);

  /// dL/d(input) of some distinct rows of the last forward: row k of the result belongs to forward
  /// row rows[k] and comes from row k of `grad_output` (at least rows.size() rows). No parameter
  /// gradients, and the cost scales with rows.size(): a loss that reaches each sample through
  /// only one of several networks (min(Q1, Q2)) backpropagates each sample once. No allocation
  /// after the first call for a batch size.
  ConstRows<T> input_gradient_of_rows(const RowIndices& rows, const Matrix<T>& grad_output);

  const Matrix<T>& output() const { return acts_[output_]; }
  const Matrix<T>& input_gradient() const { return grads_acts_.front(); }
  /// Input of layer i of the last forward (i = num_layers(): the output).
  const Matrix<T>& activation(int i) const { return acts_[i]; }
  /// dL/d(activation(i)) of the last backward, for i >= 1 (and i = 0 after an input_grad pass).
  const Matrix<T>& activation_gradient(int i) const { return grads_acts_[i]; }

  std::vector<NamedParameter> named_parameters(const std::string& prefix = {}) const;
  /// Copies parameter values from a network of the same architecture in another precision.
  template <typename U>
  void copy_parameters_from(const Network<U>& other) {
    parameters() = other.parameters().template cast<T>();
  }
  /// "linear(30,256) relu linear(256,256) relu linear(256,1)"
  std::string describe() const;

 private:
  void rebind_layers();
  void check_input(const char* what, const Matrix<T>& x) const;  // layers and width
  void require_forward(const char* what) const;                  // throws after infer()
  std::vector<std::unique_ptr<Layer<T>>> layers_;
  std::vector<std::string> names_;
  std::size_t size_ = 0;
  Vector<T> own_params_, own_grads_;
  T* params_ = nullptr;
  T* grads_ = nullptr;
  std::vector<Matrix<T>> acts_{1};
  std::size_t output_ = 0;  // the last pass's output is acts_[output_]
  bool inferred_ = false;   // the last pass was infer(): acts_ are not a forward's
  std::vector<Matrix<T>> grads_acts_{1};
  std::vector<Matrix<T>> row_grads_{1};  // input_gradient_of_rows's, sized for the whole batch
  std::vector<bool> row_seen_;
  std::vector<std::pair<std::size_t, std::size_t>> frozen_;  // offset and size of each
};

/// Several networks laid out one after another in one parameter buffer and one gradient buffer.
/// The networks must outlive the group and not be rebuilt while it lives.
template <typename T>
class ParameterGroup {
 public:
  ParameterGroup() = default;
  explicit ParameterGroup(const std::vector<Network<T>*>& networks);
  ParameterGroup(const ParameterGroup&) = delete;
  ParameterGroup& operator=(const ParameterGroup&) = delete;
  VectorMap<T> parameters() { return VectorMap<T>(params_.data(), params_.size()); }
  ConstVectorMap<T> parameters() const { return ConstVectorMap<T>(params_.data(), params_.size()); }
  VectorMap<T> gradients() { return VectorMap<T>(grads_.data(), grads_.size()); }
  void zero_grad() { set_zero(gradients()); }
  std::size_t size() const { return params_.size(); }

 private:
  Vector<T> params_, grads_;
};

}  // namespace ntk_sac::nn
