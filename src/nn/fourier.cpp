// GCC 12 reports a false "used uninitialized" inside its own AVX-512 intrinsics
// (_mm512_undefined_epi32, inlined through Eigen's vectorised sin/cos) at -O3, at the header's
// location: it can only be silenced before the headers (as in pretrain/gaussian.cpp).
#pragma GCC diagnostic ignored "-Wuninitialized"

#include "ntk_sac/nn/fourier.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/init.h"

namespace ntk_sac::nn {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

FeatureKind parse_features(const std::string& name) {
  if (name == "none") return FeatureKind::kNone;
  if (name == "lff") return FeatureKind::kLff;
  if (name == "rff") return FeatureKind::kRff;
  throw std::invalid_argument("unknown features '" + name + "' (expected none, lff or rff)");
}

std::string to_string(FeatureKind kind) {
  return kind == FeatureKind::kNone ? "none" : (kind == FeatureKind::kLff ? "lff" : "rff");
}

template <typename T>
FourierFeatures<T>::FourierFeatures(int inputs, int features, double scale, bool frozen)
    : in_(inputs), features_(features), scale_(scale), frozen_(frozen) {
  if (inputs <= 0 || features <= 0)
    throw std::invalid_argument("Fourier features: inputs and features must be positive (got " +
                                std::to_string(inputs) + " inputs, " + std::to_string(features) +
                                " features)");
  if (!(scale > 0) || !std::isfinite(scale))
    throw std::invalid_argument("Fourier features: scale must be a positive number (got " +
                                std::to_string(scale) + ")");
}

template <typename T>
void FourierFeatures<T>::bind(T* params, T* grads) {
  w_ = params;
  b_ = params + std::size_t(features_) * in_;
  dw_ = grads;
  db_ = grads + std::size_t(features_) * in_;
}

template <typename T>
void FourierFeatures<T>::initialize(Init /*scheme*/, std::mt19937_64& rng) {
  const std::size_t n = std::size_t(features_) * in_;
  normal_(w_, n, rng);
  VectorMap<T>(w_, Eigen::Index(n)) *= T(scale_ / in_);
  uniform_(b_, std::size_t(features_), -1.0, 1.0, rng);
}

template <typename T>
void FourierFeatures<T>::forward(const Matrix<T>& in, Matrix<T>& out) {
  for_row_blocks(out.rows(), out.cols(), [&](Eigen::Index r, Eigen::Index n) {
    out.middleRows(r, n).rowwise() = ConstVectorMap<T>(b_, features_).transpose();
  });
  gemm<T>(false, true, int(in.rows()), features_, in_, T(1), in.data(), in_, w_, in_, T(1),
          out.data(), features_);
  slope_.resize(out.rows(), features_);
  for_row_blocks(out.rows(), out.cols(), [&](Eigen::Index r, Eigen::Index n) {
    auto z = out.middleRows(r, n).array();
    slope_.middleRows(r, n).array() = T(kPi) * (T(kPi) * z).cos();
    z = (T(kPi) * z).sin();
  });
}

template <typename T>
void FourierFeatures<T>::forward_one(const Vector<T>& x, Vector<T>& y) const {
  y.noalias() = ConstMatrixMap<T>(w_, features_, in_) * x;
  y = (T(kPi) * (y + ConstVectorMap<T>(b_, features_)).array()).sin().matrix();
}

template <typename T>
void FourierFeatures<T>::backward(const Matrix<T>& in, const Matrix<T>& /*out*/,
                                  const Matrix<T>& grad_out, Matrix<T>* grad_in, bool param_grads,
                                  bool accumulate) {
  const int batch = int(in.rows());
  dz_.resize(batch, features_);
  for_row_blocks(batch, features_, [&](Eigen::Index r, Eigen::Index n) {
    dz_.middleRows(r, n) = grad_out.middleRows(r, n).cwiseProduct(slope_.middleRows(r, n));
  });
  if (param_grads) {
    // dW (+)= dZ^T X (zero when frozen), dc (+)= column sums of dZ.
    if (!frozen_)
      gemm<T>(true, false, features_, in_, batch, T(1), dz_.data(), features_, in.data(), in_,
              T(accumulate ? 1 : 0), dw_, in_);
    else if (!accumulate)
      VectorMap<T>(dw_, Eigen::Index(features_) * in_).setZero();
    if (accumulate)
      VectorMap<T>(db_, features_) += dz_.colwise().sum().transpose();
    else
      VectorMap<T>(db_, features_) = dz_.colwise().sum().transpose();
  }
  if (grad_in)
    gemm<T>(false, false, batch, in_, features_, T(1), dz_.data(), features_, w_, in_, T(0),
            grad_in->data(), in_);
}

template <typename T>
void FourierFeatures<T>::backward_rows(const Matrix<T>& /*out*/, const RowIndices& rows,
                                       const Matrix<T>& grad_out, Matrix<T>& grad_in) {
  const auto n = Eigen::Index(rows.size());
  if (dz_.rows() < n || dz_.cols() != features_)  // sized once for the whole batch
    dz_.resize(std::max(n, slope_.rows()), features_);
  dz_.topRows(n) = grad_out.topRows(n).cwiseProduct(slope_(rows_of(rows), Eigen::all));
  gemm<T>(false, false, int(n), in_, features_, T(1), dz_.data(), features_, w_, in_, T(0),
          grad_in.data(), in_);
}

template class FourierFeatures<float>;
template class FourierFeatures<double>;

}  // namespace ntk_sac::nn
