#include "ntk_sac/nn/conv.h"

#include <cmath>
#include <stdexcept>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/init.h"

namespace ntk_sac::nn {

template <typename T>
Conv2d<T>::Conv2d(ImageShape input, int out_channels, int kernel, int stride)
    : in_(input), kernel_(kernel), stride_(stride) {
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
void Conv2d<T>::forward(const Matrix<T>& in, Matrix<T>& out) {
  const Eigen::Index batch = in.rows(), pixels = Eigen::Index(out_.height) * out_.width;
  const int k = kernel_, plane = in_.height * in_.width;
  patches_.resize(batch * pixels, patch_size());
  // Row (b, oh, ow) of patches_ is the receptive field of that output pixel, in the weight's
  // (channel, row, column) order.
  parallel_blocks(batch, 2, [&](std::int64_t begin, std::int64_t count) {
    for (Eigen::Index b = begin; b < begin + count; ++b)
      for (int oh = 0; oh < out_.height; ++oh)
        for (int ow = 0; ow < out_.width; ++ow) {
          T* patch = patches_.row(b * pixels + oh * out_.width + ow).data();
          const T* corner = in.row(b).data() + (oh * stride_) * in_.width + ow * stride_;
          for (int c = 0; c < in_.channels; ++c)
            for (int i = 0; i < k; ++i)
              for (int j = 0; j < k; ++j) *patch++ = corner[c * plane + i * in_.width + j];
        }
  });
  pixels_.resize(batch * pixels, out_.channels);
  pixels_.rowwise() = ConstVectorMap<T>(b_, out_.channels).transpose();
  gemm<T>(false, true, int(pixels_.rows()), out_.channels, patch_size(), T(1), patches_.data(),
          patch_size(), w_, patch_size(), T(1), pixels_.data(), out_.channels);
  // Channels last -> each image's (C, H, W).
  for (Eigen::Index b = 0; b < batch; ++b)
    MatrixMap<T>(out.row(b).data(), out_.channels, pixels) =
        pixels_.middleRows(b * pixels, pixels).transpose();
}

template <typename T>
void Conv2d<T>::backward(const Matrix<T>& /*in*/, const Matrix<T>& /*out*/,
                         const Matrix<T>& grad_out, Matrix<T>* grad_in, bool param_grads,
                         bool accumulate) {
  const Eigen::Index batch = grad_out.rows(), pixels = Eigen::Index(out_.height) * out_.width;
  const int k = kernel_, plane = in_.height * in_.width;
  // dL/d(product), channels last again; pixels_ is free after forward.
  for (Eigen::Index b = 0; b < batch; ++b)
    pixels_.middleRows(b * pixels, pixels) =
        ConstMatrixMap<T>(grad_out.row(b).data(), out_.channels, pixels).transpose();
  if (param_grads) {
    gemm<T>(true, false, out_.channels, patch_size(), int(pixels_.rows()), T(1), pixels_.data(),
            out_.channels, patches_.data(), patch_size(), T(accumulate ? 1 : 0), dw_, patch_size());
    if (accumulate)
      VectorMap<T>(db_, out_.channels) += pixels_.colwise().sum().transpose();
    else
      VectorMap<T>(db_, out_.channels) = pixels_.colwise().sum().transpose();
  }
  if (!grad_in) return;
  grad_patches_.resize(pixels_.rows(), patch_size());
  gemm<T>(false, false, int(pixels_.rows()), patch_size(), out_.channels, T(1), pixels_.data(),
          out_.channels, w_, patch_size(), T(0), grad_patches_.data(), patch_size());
  // Each input pixel gets the sum over the patches it appears in.
  grad_in->setZero();
  parallel_blocks(batch, 2, [&](std::int64_t begin, std::int64_t count) {
    for (Eigen::Index b = begin; b < begin + count; ++b)
      for (int oh = 0; oh < out_.height; ++oh)
        for (int ow = 0; ow < out_.width; ++ow) {
          const T* patch = grad_patches_.row(b * pixels + oh * out_.width + ow).data();
          T* corner = grad_in->row(b).data() + (oh * stride_) * in_.width + ow * stride_;
          for (int c = 0; c < in_.channels; ++c)
            for (int i = 0; i < k; ++i)
              for (int j = 0; j < k; ++j) corner[c * plane + i * in_.width + j] += *patch++;
        }
  });
}

template class Conv2d<float>;
template class Conv2d<double>;

}  // namespace ntk_sac::nn
