#include "ntk_sac/nn/conv.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/init.h"

namespace ntk_sac::nn {

template <typename T>
Conv2d<T>::Conv2d(ImageShape input, int out_channels, int kernel, int stride,
                  Eigen::Index chunk_elements)
    : in_(input), kernel_(kernel), stride_(stride), chunk_elements_(chunk_elements) {
  if (input.channels < 1 || out_channels < 1 || kernel < 1 || stride < 1 || input.height < kernel ||
      input.width < kernel)
    throw std::invalid_argument("Conv2d: " + std::to_string(kernel) + "x" + std::to_string(kernel) +
                                " kernel, stride " + std::to_string(stride) + ", " +
                                std::to_string(out_channels) + " filters do not fit an image of " +
                                std::to_string(input.channels) + "x" +
                                std::to_string(input.height) + "x" + std::to_string(input.width));
  out_ = {out_channels, (input.height - kernel) / stride + 1, (input.width - kernel) / stride + 1};
}

template <typename T>
void Conv2d<T>::bind(T* params, T* grads) {
  const std::size_t weights = std::size_t(out_.channels) * patch_size();
  w_ = params;
  b_ = params + weights;
  dw_ = grads;
  db_ = grads + weights;
}

template <typename T>
void Conv2d<T>::initialize(Init scheme, std::mt19937_64& rng) {
  if (scheme == Init::kOrthogonal) {
    orthogonal_(MatrixMap<T>(w_, out_.channels, patch_size()), rng);
    VectorMap<T>(b_, out_.channels).setZero();
  } else {
    const double bound = 1.0 / std::sqrt(double(patch_size()));
    uniform_(w_, std::size_t(out_.channels) * patch_size(), -bound, bound, rng);
    uniform_(b_, std::size_t(out_.channels), -bound, bound, rng);
  }
}

template <typename T>
Eigen::Index Conv2d<T>::chunk_images() const {
  return std::max<Eigen::Index>(1, chunk_elements_ / (Eigen::Index(pixels()) * patch_size()));
}

template <typename T>
void Conv2d<T>::lower(const Matrix<T>& in, Eigen::Index first, Eigen::Index count) {
  const int k = kernel_, plane = in_.height * in_.width;
  const Eigen::Index rows = Eigen::Index(chunk_images()) * pixels();
  if (patches_.rows() != rows || patches_.cols() != patch_size())
    patches_.resize(rows, patch_size());
  parallel_blocks(count, 2, [&](std::int64_t begin, std::int64_t n) {
    for (Eigen::Index b = begin; b < begin + n; ++b)
      for (int oh = 0; oh < out_.height; ++oh)
        for (int ow = 0; ow < out_.width; ++ow) {
          T* patch = patches_.row((b * out_.height + oh) * out_.width + ow).data();
          const T* corner = in.row(first + b).data() + (oh * stride_) * in_.width + ow * stride_;
          for (int c = 0; c < in_.channels; ++c)
            for (int i = 0; i < k; ++i)
              for (int j = 0; j < k; ++j) *patch++ = corner[c * plane + i * in_.width + j];
        }
  });
}

template <typename T>
void Conv2d<T>::forward(const Matrix<T>& in, Matrix<T>& out) {
  const Eigen::Index chunk = chunk_images(), p = pixels();
  if (pixels_.rows() != chunk * p || pixels_.cols() != out_.channels)
    pixels_.resize(chunk * p, out_.channels);
  for (Eigen::Index first = 0; first < in.rows(); first += chunk) {
    const Eigen::Index count = std::min(chunk, in.rows() - first);
    lower(in, first, count);
    pixels_.topRows(count * p).rowwise() = ConstVectorMap<T>(b_, out_.channels).transpose();
    gemm<T>(false, true, int(count * p), out_.channels, patch_size(), T(1), patches_.data(),
            patch_size(), w_, patch_size(), T(1), pixels_.data(), out_.channels);
    for (Eigen::Index b = 0; b < count; ++b)  // channels last -> each image's (C, H, W)
      MatrixMap<T>(out.row(first + b).data(), out_.channels, p) =
          pixels_.middleRows(b * p, p).transpose();
  }
}

template <typename T>
void Conv2d<T>::backward(const Matrix<T>& in, const Matrix<T>& /*out*/, const Matrix<T>& grad_out,
                         Matrix<T>* grad_in, bool param_grads, bool accumulate) {
  const Eigen::Index chunk = chunk_images(), p = pixels();
  const int k = kernel_, plane = in_.height * in_.width;
  if (pixels_.rows() != chunk * p || pixels_.cols() != out_.channels)
    pixels_.resize(chunk * p, out_.channels);
  if (grad_in) {
    grad_in->setZero();
    if (grad_patches_.rows() != chunk * p || grad_patches_.cols() != patch_size())
      grad_patches_.resize(chunk * p, patch_size());
  }
  for (Eigen::Index first = 0; first < in.rows(); first += chunk) {
    const Eigen::Index count = std::min(chunk, in.rows() - first);
    const int rows = int(count * p);
    for (Eigen::Index b = 0; b < count; ++b)  // dL/d(product), channels last again
      pixels_.middleRows(b * p, p) =
          ConstMatrixMap<T>(grad_out.row(first + b).data(), out_.channels, p).transpose();
    if (param_grads) {
      lower(in, first, count);
      const bool overwrite = first == 0 && !accumulate;
      gemm<T>(true, false, out_.channels, patch_size(), rows, T(1), pixels_.data(), out_.channels,
              patches_.data(), patch_size(), T(overwrite ? 0 : 1), dw_, patch_size());
      VectorMap<T> db(db_, out_.channels);
      if (overwrite) db.setZero();
      db += pixels_.topRows(rows).colwise().sum().transpose();
    }
    if (!grad_in) continue;
    gemm<T>(false, false, rows, patch_size(), out_.channels, T(1), pixels_.data(), out_.channels,
            w_, patch_size(), T(0), grad_patches_.data(), patch_size());
    // Each input pixel gets the sum over the patches it appears in.
    parallel_blocks(count, 2, [&](std::int64_t begin, std::int64_t n) {
      for (Eigen::Index b = begin; b < begin + n; ++b)
        for (int oh = 0; oh < out_.height; ++oh)
          for (int ow = 0; ow < out_.width; ++ow) {
            const T* patch = grad_patches_.row((b * out_.height + oh) * out_.width + ow).data();
            T* corner = grad_in->row(first + b).data() + (oh * stride_) * in_.width + ow * stride_;
            for (int c = 0; c < in_.channels; ++c)
              for (int i = 0; i < k; ++i)
                for (int j = 0; j < k; ++j) corner[c * plane + i * in_.width + j] += *patch++;
          }
    });
  }
}

template class Conv2d<float>;
template class Conv2d<double>;

}  // namespace ntk_sac::nn
