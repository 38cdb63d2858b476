// Learned Fourier features, the first layer of FFN's critics and actors (Yang, Ajay and Agrawal,
// "Overcoming the spectral bias of neural value approximation", ICLR 2022; code geyang/ffn):
//   y = sin(pi (x W^T + c)),  W [features, inputs] ~ N(0, (scale / inputs)^2),  c ~ U(-1, 1).
// W is trained (LFF) or frozen (RFF, random Fourier features: its gradient is always zero, so no
// optimiser moves it). Parameters are named as FFN's LFF module, linear.weight and linear.bias.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ntk_sac/nn/layer.h"

namespace ntk_sac::nn {

enum class FeatureKind { kNone, kLff, kRff };

FeatureKind parse_features(const std::string& name);  ///< "none", "lff" or "rff"; throws otherwise
std::string to_string(FeatureKind kind);

/// Fourier features in front of an MLP: kNone is a plain MLP (width and scale unused).
struct FourierSpec {
  FeatureKind kind = FeatureKind::kNone;
  int width = 0;     ///< features (outputs of the layer)
  double scale = 0;  ///< W's standard deviation is scale / inputs
  bool enabled() const { return kind != FeatureKind::kNone; }
};

template <typename T>
class FourierFeatures : public Layer<T> {
 public:
  /// Throws std::invalid_argument unless inputs and features are positive and scale is a positive
  /// finite number.
  FourierFeatures(int inputs, int features, double scale, bool frozen);
  std::string type() const override { return frozen_ ? "rff" : "lff"; }
  int in_features() const override { return in_; }
  int out_features() const override { return features_; }
  std::vector<ParameterShape> parameter_shapes() const override {
    return {{"linear.weight", {features_, in_}, frozen_}, {"linear.bias", {features_}}};
  }
  void bind(T* params, T* grads) override;
  /// FFN's initialisation whatever the scheme (pytorch_sac's weight_init never reaches it).
  void initialize(Init scheme, std::mt19937_64& rng) override;
  void forward(const Matrix<T>& in, Matrix<T>& out) override;
  /// y = sin(pi (W x + c)) of one sample (sized `features`), keeping nothing for backward.
  void forward_one(const Vector<T>& x, Vector<T>& y) const;
  void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                Matrix<T>* grad_in, bool param_grads, bool accumulate) override;
  bool has_backward_rows() const override { return true; }
  void backward_rows(const Matrix<T>& out, const RowIndices& rows, const Matrix<T>& grad_out,
                     Matrix<T>& grad_in) override;
  std::unique_ptr<Layer<T>> clone() const override {
    return std::make_unique<FourierFeatures>(in_, features_, scale_, frozen_);
  }

  const T* weight() const { return w_; }
  const T* bias() const { return b_; }
  double scale() const { return scale_; }
  bool frozen() const { return frozen_; }
  /// dy/dz = pi cos(pi z) of the last forward (B x features), z = x W^T + c: a per-sample
  /// gradient of W is (dL/dy o slope)^T x, of c the same without x (the NTK's closed form).
  const Matrix<T>& slope() const { return slope_; }

 private:
  int in_, features_;
  double scale_;
  bool frozen_;
  T *w_ = nullptr, *b_ = nullptr, *dw_ = nullptr, *db_ = nullptr;
  Matrix<T> slope_;  // pi cos(pi z) of the last forward
  Matrix<T> dz_;     // dL/dz, sized for the whole batch
};

}  // namespace ntk_sac::nn
