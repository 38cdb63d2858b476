#include <algorithm>
#include <cmath>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/init.h"
#include "ntk_sac/nn/layer.h"

namespace ntk_sac::nn {

// ---- Linear ---------------------------------------------------------------------------------

template <typename T>
void Linear<T>::bind(T* params, T* grads) {
  w_ = params;
  b_ = params + std::size_t(out_) * in_;
  dw_ = grads;
  db_ = grads + std::size_t(out_) * in_;
}

template <typename T>
void Linear<T>::initialize(Init scheme, std::mt19937_64& rng) {
  if (scheme == Init::kOrthogonal) {
    orthogonal_(MatrixMap<T>(w_, out_, in_), rng);
    VectorMap<T>(b_, out_).setZero();
  } else {
    const double bound = 1.0 / std::sqrt(double(in_));
    uniform_(w_, std::size_t(out_) * in_, -bound, bound, rng);
    uniform_(b_, std::size_t(out_), -bound, bound, rng);
  }
}

template <typename T>
void Linear<T>::forward(const Matrix<T>& in, Matrix<T>& out) {
  for_row_blocks(out.rows(), out.cols(), [&](Eigen::Index r, Eigen::Index n) {
    out.middleRows(r, n).rowwise() = ConstVectorMap<T>(b_, out_).transpose();
  });
  gemm<T>(false, true, int(in.rows()), out_, in_, T(1), in.data(), in_, w_, in_, T(1), out.data(),
          out_);
}

template <typename T>
void Linear<T>::backward(const Matrix<T>& in, const Matrix<T>& /*out*/, const Matrix<T>& grad_out,
                         Matrix<T>* grad_in, bool param_grads, bool accumulate) {
  const int batch = int(in.rows());
  if (param_grads) {
    // dW (+)= dY^T X, db (+)= column sums of dY.
    gemm<T>(true, false, out_, in_, batch, T(1), grad_out.data(), out_, in.data(), in_,
            T(accumulate ? 1 : 0), dw_, in_);
    if (accumulate)
      VectorMap<T>(db_, out_) += grad_out.colwise().sum().transpose();
    else
      VectorMap<T>(db_, out_) = grad_out.colwise().sum().transpose();
  }
  if (grad_in) input_gradient(batch, grad_out, *grad_in);
}

template <typename T>
void Linear<T>::backward_rows(const Matrix<T>& /*out*/, const RowIndices& rows,
                              const Matrix<T>& grad_out, Matrix<T>& grad_in) {
  input_gradient(int(rows.size()), grad_out, grad_in);
}

template <typename T>
void Linear<T>::input_gradient(int rows, const Matrix<T>& grad_out, Matrix<T>& grad_in) const {
  // dX = dY W over the first `rows` rows
  gemm<T>(false, false, rows, in_, out_, T(1), grad_out.data(), out_, w_, in_, T(0), grad_in.data(),
          in_);
}

// ---- Activations ----------------------------------------------------------------------------

template <typename T>
void ReLU<T>::forward(const Matrix<T>& in, Matrix<T>& out) {
  for_row_blocks(in.rows(), in.cols(), [&](Eigen::Index r, Eigen::Index n) {
    out.middleRows(r, n) = in.middleRows(r, n).cwiseMax(T(0));
  });
}

template <typename T>
void ReLU<T>::backward(const Matrix<T>& /*in*/, const Matrix<T>& out, const Matrix<T>& grad_out,
                       Matrix<T>* grad_in, bool /*param_grads*/, bool /*accumulate*/) {
  if (!grad_in) return;
  for_row_blocks(out.rows(), out.cols(), [&](Eigen::Index r, Eigen::Index n) {
    grad_in->middleRows(r, n) =
        (out.middleRows(r, n).array() > T(0)).select(grad_out.middleRows(r, n), T(0));
  });
}

template <typename T>
void ReLU<T>::backward_rows(const Matrix<T>& out, const RowIndices& rows, const Matrix<T>& grad_out,
                            Matrix<T>& grad_in) {
  const auto n = Eigen::Index(rows.size());
  grad_in.topRows(n) =
      (out(rows_of(rows), Eigen::all).array() > T(0)).select(grad_out.topRows(n), T(0));
}

template <typename T>
void Tanh<T>::forward(const Matrix<T>& in, Matrix<T>& out) {
  for_row_blocks(in.rows(), in.cols(), [&](Eigen::Index r, Eigen::Index n) {
    out.middleRows(r, n) = in.middleRows(r, n).array().tanh();
  });
}

template <typename T>
void Tanh<T>::backward(const Matrix<T>& /*in*/, const Matrix<T>& out, const Matrix<T>& grad_out,
                       Matrix<T>* grad_in, bool /*param_grads*/, bool /*accumulate*/) {
  if (!grad_in) return;
  for_row_blocks(out.rows(), out.cols(), [&](Eigen::Index r, Eigen::Index n) {
    grad_in->middleRows(r, n) =
        grad_out.middleRows(r, n).array() * (T(1) - out.middleRows(r, n).array().square());
  });
}

template <typename T>
void Tanh<T>::backward_rows(const Matrix<T>& out, const RowIndices& rows, const Matrix<T>& grad_out,
                            Matrix<T>& grad_in) {
  const auto n = Eigen::Index(rows.size());
  grad_in.topRows(n) =
      grad_out.topRows(n).array() * (T(1) - out(rows_of(rows), Eigen::all).array().square());
}

// ---- LayerNorm ------------------------------------------------------------------------------

template <typename T>
void LayerNorm<T>::bind(T* params, T* grads) {
  gamma_ = params;
  beta_ = params + features_;
  dgamma_ = grads;
  dbeta_ = grads + features_;
}

template <typename T>
void LayerNorm<T>::initialize(Init /*scheme*/, std::mt19937_64& /*rng*/) {
  VectorMap<T>(gamma_, features_).setOnes();
  VectorMap<T>(beta_, features_).setZero();
}

template <typename T>
void LayerNorm<T>::forward(const Matrix<T>& in, Matrix<T>& out) {
  const auto n = T(features_);
  rstd_.resize(in.rows());
  xhat_.resize(in.rows(), in.cols());
  for (Eigen::Index i = 0; i < in.rows(); ++i) {  // per-row reductions of one sample
    const T mean = in.row(i).sum() / n;
    const T var = (in.row(i).array() - mean).square().sum() / n;
    rstd_[i] = T(1) / std::sqrt(var + eps_);
    xhat_.row(i) = (in.row(i).array() - mean) * rstd_[i];
  }
  out = (xhat_.array().rowwise() * ConstVectorMap<T>(gamma_, features_).transpose().array())
            .rowwise() +
        ConstVectorMap<T>(beta_, features_).transpose().array();
}

template <typename T>
void LayerNorm<T>::backward(const Matrix<T>& /*in*/, const Matrix<T>& /*out*/,
                            const Matrix<T>& grad_out, Matrix<T>* grad_in, bool param_grads,
                            bool accumulate) {
  if (param_grads) {
    VectorMap<T> dgamma(dgamma_, features_), dbeta(dbeta_, features_);
    if (!accumulate) {
      dgamma.setZero();
      dbeta.setZero();
    }
    dgamma += (grad_out.array() * xhat_.array()).colwise().sum().transpose().matrix();
    dbeta += grad_out.colwise().sum().transpose();
  }
  if (grad_in)
    input_gradient(
        grad_out, grad_out.rows(), [](Eigen::Index i) { return i; }, *grad_in);
}

template <typename T>
void LayerNorm<T>::backward_rows(const Matrix<T>& /*out*/, const RowIndices& rows,
                                 const Matrix<T>& grad_out, Matrix<T>& grad_in) {
  input_gradient(
      grad_out, Eigen::Index(rows.size()), [&](Eigen::Index k) { return rows[k]; }, grad_in);
}

// dx = rstd * (g - mean(g) - xhat * mean(g * xhat)), g = dy * gamma, for the first n rows of
// grad_out, row k belonging to forward row row_of(k).
template <typename T>
template <typename RowOf>
void LayerNorm<T>::input_gradient(const Matrix<T>& grad_out, Eigen::Index n, RowOf row_of,
                                  Matrix<T>& grad_in) {
  if (scratch_.rows() < n || scratch_.cols() != features_)  // sized once for the whole batch
    scratch_.resize(std::max(n, xhat_.rows()), features_);
  scratch_.topRows(n) = grad_out.topRows(n).array().rowwise() *
                        ConstVectorMap<T>(gamma_, features_).transpose().array();
  const auto f = T(features_);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index i = row_of(k);
    const T mean_g = scratch_.row(k).sum() / f;
    const T mean_gx = scratch_.row(k).dot(xhat_.row(i)) / f;
    grad_in.row(k) = rstd_[i] * (scratch_.row(k).array() - mean_g - xhat_.row(i).array() * mean_gx);
  }
}

template class Linear<float>;
template class Linear<double>;
template class ReLU<float>;
template class ReLU<double>;
template class Tanh<float>;
template class Tanh<double>;
template class LayerNorm<float>;
template class LayerNorm<double>;

}  // namespace ntk_sac::nn
