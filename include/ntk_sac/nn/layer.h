// A layer of a network: a batched map from B x in_features to B x out_features with optional
// parameters. Parameters and their gradients live in the owning network's contiguous buffers;
// a layer only holds pointers into them (bind()). New kinds of layer (convolutions, Fourier
// features) derive from Layer and need no change elsewhere.
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "ntk_sac/nn/tensor.h"

namespace ntk_sac::nn {

/// One named parameter tensor of a layer, e.g. {"weight", {out, in}}.
struct ParameterShape {
  std::string name;
  std::vector<std::int64_t> shape;
  /// Not trained: its gradient is always zero (so Adam and SGD never move it) and it is outside
  /// the tangent kernel (e.g. the random Fourier features' W).
  bool frozen = false;
  std::size_t size() const {
    std::size_t n = 1;
    for (auto d : shape) n *= static_cast<std::size_t>(d);
    return n;
  }
};

enum class Init {
  kOrthogonal,     ///< pytorch_sac's weight_init: orthogonal weights (gain 1), zero bias
  kPyTorchDefault  ///< torch.nn.Linear's reset_parameters: U(+-1/sqrt(fan_in)) for both
};

template <typename T>
class Layer {
 public:
  virtual ~Layer() = default;
  /// Type name as it appears in checkpoint metadata: "linear", "relu", "tanh", "layer_norm".
  virtual std::string type() const = 0;
  virtual int in_features() const = 0;
  virtual int out_features() const = 0;
  virtual std::vector<ParameterShape> parameter_shapes() const { return {}; }
  std::size_t num_parameters() const {
    std::size_t n = 0;
    for (const auto& p : parameter_shapes()) n += p.size();
    return n;
  }
  /// Points the layer at its slice of the network's parameter and gradient buffers.
  virtual void bind(T* /*params*/, T* /*grads*/) {}
  virtual void initialize(Init /*scheme*/, std::mt19937_64& /*rng*/) {}

  /// out = f(in); `out` is already sized B x out_features. May cache what backward needs.
  virtual void forward(const Matrix<T>& in, Matrix<T>& out) = 0;
  /// Given the forward's in/out and dL/d(out): adds dL/d(params) to the gradient buffer when
  /// `param_grads` (overwrites it instead when not `accumulate`), and writes dL/d(in) into
  /// `grad_in` when it is not null (sized B x in).
  virtual void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                        Matrix<T>* grad_in, bool param_grads, bool accumulate) = 0;
  /// Input-only backward of some rows of the last forward: for k < rows.size(), row k of
  /// `grad_in` gets dL/d(in) of forward row rows[k] from row k of `grad_out` (both have at least
  /// rows.size() rows). Without parameter gradients rows are independent, so the cost scales with
  /// the rows asked for. Only for layers with has_backward_rows() (Network backpropagates the
  /// whole batch through others).
  virtual bool has_backward_rows() const { return false; }
  virtual void backward_rows(const Matrix<T>& /*out*/, const RowIndices& /*rows*/,
                             const Matrix<T>& /*grad_out*/, Matrix<T>& /*grad_in*/) {
    throw std::logic_error("layer " + type() + " has no backward_rows");
  }

  /// Whether out = f(in) entry by entry, so that forward may write over its own input
  /// (Network::infer does).
  virtual bool elementwise() const { return false; }

  virtual std::unique_ptr<Layer<T>> clone() const = 0;
};

/// Fully connected: out = in W^T + b, W stored [out, in] row-major as torch.nn.Linear.
template <typename T>
class Linear : public Layer<T> {
 public:
  Linear(int in, int out) : in_(in), out_(out) {}
  std::string type() const override { return "linear"; }
  int in_features() const override { return in_; }
  int out_features() const override { return out_; }
  std::vector<ParameterShape> parameter_shapes() const override {
    return {{"weight", {out_, in_}}, {"bias", {out_}}};
  }
  void bind(T* params, T* grads) override;
  void initialize(Init scheme, std::mt19937_64& rng) override;
  void forward(const Matrix<T>& in, Matrix<T>& out) override;
  void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                Matrix<T>* grad_in, bool param_grads, bool accumulate) override;
  bool has_backward_rows() const override { return true; }
  void backward_rows(const Matrix<T>& out, const RowIndices& rows, const Matrix<T>& grad_out,
                     Matrix<T>& grad_in) override;
  std::unique_ptr<Layer<T>> clone() const override { return std::make_unique<Linear>(in_, out_); }

  const T* weight() const { return w_; }
  const T* bias() const { return b_; }

 private:
  void input_gradient(int rows, const Matrix<T>& grad_out, Matrix<T>& grad_in) const;
  int in_, out_;
  T *w_ = nullptr, *b_ = nullptr, *dw_ = nullptr, *db_ = nullptr;
};

/// Elementwise activation; it has no parameters.
template <typename T>
class Activation : public Layer<T> {
 public:
  explicit Activation(int features) : features_(features) {}
  int in_features() const override { return features_; }
  int out_features() const override { return features_; }

 protected:
  int features_;
};

template <typename T>
class ReLU : public Activation<T> {
 public:
  using Activation<T>::Activation;
  std::string type() const override { return "relu"; }
  bool elementwise() const override { return true; }
  void forward(const Matrix<T>& in, Matrix<T>& out) override;
  void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                Matrix<T>* grad_in, bool param_grads, bool accumulate) override;
  bool has_backward_rows() const override { return true; }
  void backward_rows(const Matrix<T>& out, const RowIndices& rows, const Matrix<T>& grad_out,
                     Matrix<T>& grad_in) override;
  std::unique_ptr<Layer<T>> clone() const override {
    return std::make_unique<ReLU>(this->features_);
  }
};

template <typename T>
class Tanh : public Activation<T> {
 public:
  using Activation<T>::Activation;
  std::string type() const override { return "tanh"; }
  bool elementwise() const override { return true; }
  void forward(const Matrix<T>& in, Matrix<T>& out) override;
  void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                Matrix<T>* grad_in, bool param_grads, bool accumulate) override;
  bool has_backward_rows() const override { return true; }
  void backward_rows(const Matrix<T>& out, const RowIndices& rows, const Matrix<T>& grad_out,
                     Matrix<T>& grad_in) override;
  std::unique_ptr<Layer<T>> clone() const override {
    return std::make_unique<Tanh>(this->features_);
  }
};

/// torch.nn.LayerNorm over the features of each sample: gain "weight" (1), bias "bias" (0).
template <typename T>
class LayerNorm : public Layer<T> {
 public:
  explicit LayerNorm(int features, T eps = T(1e-5)) : features_(features), eps_(eps) {}
  std::string type() const override { return "layer_norm"; }
  int in_features() const override { return features_; }
  int out_features() const override { return features_; }
  std::vector<ParameterShape> parameter_shapes() const override {
    return {{"weight", {features_}}, {"bias", {features_}}};
  }
  void bind(T* params, T* grads) override;
  void initialize(Init scheme, std::mt19937_64& rng) override;
  void forward(const Matrix<T>& in, Matrix<T>& out) override;
  void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                Matrix<T>* grad_in, bool param_grads, bool accumulate) override;
  bool has_backward_rows() const override { return true; }
  void backward_rows(const Matrix<T>& out, const RowIndices& rows, const Matrix<T>& grad_out,
                     Matrix<T>& grad_in) override;
  std::unique_ptr<Layer<T>> clone() const override {
    return std::make_unique<LayerNorm>(features_, eps_);
  }
  /// Normalised input and 1/sigma of the last forward (the NTK of a LayerNorm needs them).
  const Matrix<T>& normalized() const { return xhat_; }
  const Vector<T>& inv_std() const { return rstd_; }

 private:
  template <typename RowOf>
  void input_gradient(const Matrix<T>& grad_out, Eigen::Index n, RowOf row_of, Matrix<T>& grad_in);
  int features_;
  T eps_;
  T *gamma_ = nullptr, *beta_ = nullptr, *dgamma_ = nullptr, *dbeta_ = nullptr;
  Matrix<T> xhat_;
  Vector<T> rstd_;
  Matrix<T> scratch_;
};

}  // namespace ntk_sac::nn
