#include "ntk_sac/nn/conv.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "conv_onednn.h"
#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/init.h"

namespace ntk_sac::nn {
namespace {

template <typename T>
ConvBackend default_backend() {
  return std::is_same_v<T, float> ? ConvBackend::kOneDnn : ConvBackend::kGemm;
}

void check_backend(const std::string& layer, ConvBackend backend, bool is_float,
                   ActivationLayout in, ActivationLayout out) {
  if (backend == ConvBackend::kOneDnn && !is_float)
    throw std::invalid_argument(layer + ": the oneDNN backend is float only");
  if (backend == ConvBackend::kGemm &&
      (in == ActivationLayout::kBlocked || out == ActivationLayout::kBlocked))
    throw std::invalid_argument(layer + ": blocked image layouts need the oneDNN backend");
}

void check_layout(const std::string& layer, const char* side, ActivationLayout layout,
                  int channels) {
  if (layout == ActivationLayout::kBlocked && channels % 16 != 0)
    throw std::invalid_argument(layer + ": a blocked " + side +
                                " needs a multiple of 16 channels, not " +
                                std::to_string(channels));
}

ImageShape conv_output(ImageShape input, int out_channels, int kernel, int stride) {
  if (input.channels < 1 || out_channels < 1 || kernel < 1 || stride < 1 || input.height < kernel ||
      input.width < kernel)
    throw std::invalid_argument("Conv2d: " + std::to_string(kernel) + "x" + std::to_string(kernel) +
                                " kernel, stride " + std::to_string(stride) + ", " +
                                std::to_string(out_channels) + " filters do not fit an image of " +
                                std::to_string(input.channels) + "x" +
                                std::to_string(input.height) + "x" + std::to_string(input.width));
  return {out_channels, (input.height - kernel) / stride + 1, (input.width - kernel) / stride + 1};
}

ImageShape conv_transpose_output(ImageShape input, int out_channels, int kernel, int stride,
                                 int output_padding) {
  if (input.size() < 1 || out_channels < 1 || kernel < 1 || stride < 1 || output_padding < 0 ||
      output_padding >= stride)
    throw std::invalid_argument(
        "ConvTranspose2d: " + std::to_string(kernel) + "x" + std::to_string(kernel) +
        " kernel, stride " + std::to_string(stride) + ", output padding " +
        std::to_string(output_padding) + " (must be below the stride), " +
        std::to_string(out_channels) + " filters on an image of " + std::to_string(input.channels) +
        "x" + std::to_string(input.height) + "x" + std::to_string(input.width));
  return {out_channels, (input.height - 1) * stride + kernel + output_padding,
          (input.width - 1) * stride + kernel + output_padding};
}

}  // namespace

namespace detail {

template <typename T>
ConvolutionBase<T>::ConvolutionBase(bool transposed, ImageShape in, ImageShape out, int kernel,
                                    int stride)
    : in_(in),
      out_(out),
      kernel_(kernel),
      stride_(stride),
      transposed_(transposed),
      backend_(default_backend<T>()) {}

template <typename T>
ConvolutionBase<T>::~ConvolutionBase() = default;

template <typename T>
std::unique_ptr<Layer<T>> ConvolutionBase<T>::with_settings(
    std::unique_ptr<ConvolutionBase> copy) const {
  copy->set_backend(backend_);
  copy->set_layouts(in_layout_, out_layout_);
  return copy;
}

template <typename T>
void ConvolutionBase<T>::set_backend(ConvBackend backend) {
  check_backend(name(), backend, std::is_same_v<T, float>, in_layout_, out_layout_);
  backend_ = backend;
  fast_.reset();
}

template <typename T>
void ConvolutionBase<T>::set_layouts(ActivationLayout input, ActivationLayout output) {
  check_backend(name(), backend_, std::is_same_v<T, float>, input, output);
  check_layout(name(), "input", input, in_.channels);
  check_layout(name(), "output", output, out_.channels);
  in_layout_ = input;
  out_layout_ = output;
  fast_.reset();
}

template <typename T>
OneDnnConvolution& ConvolutionBase<T>::fast() {
  if (!fast_)
    fast_ = std::make_unique<OneDnnConvolution>(
        ConvGeometry{transposed_, in_, out_, kernel_, stride_, in_layout_, out_layout_});
  return *fast_;
}

template <typename T>
std::string ConvolutionBase<T>::implementations(int rows) {
  if (backend_ != ConvBackend::kOneDnn) return "gemm (reference)";
  return fast().implementations(rows);
}

template <typename T>
void ConvolutionBase<T>::bind(T* params, T* grads) {
  const std::size_t weights = std::size_t(weight_rows()) * weight_columns();
  w_ = params;
  b_ = params + weights;
  dw_ = grads;
  db_ = grads + weights;
}

template <typename T>
void ConvolutionBase<T>::initialize(Init scheme, std::mt19937_64& rng) {
  if (scheme == Init::kOrthogonal) {
    orthogonal_(MatrixMap<T>(w_, weight_rows(), weight_columns()), rng);
    VectorMap<T>(b_, out_.channels).setZero();
  } else {
    const double bound = 1.0 / std::sqrt(double(weight_columns()));
    uniform_(w_, std::size_t(weight_rows()) * weight_columns(), -bound, bound, rng);
    uniform_(b_, std::size_t(out_.channels), -bound, bound, rng);
  }
}

template <typename T>
void ConvolutionBase<T>::forward(const Matrix<T>& in, Matrix<T>& out) {
  if constexpr (std::is_same_v<T, float>) {
    if (backend_ == ConvBackend::kOneDnn) {
      fast().forward(int(in.rows()), in.data(), w_, b_, out.data());
      return;
    }
  }
  reference_forward(in, out);
}

template <typename T>
void ConvolutionBase<T>::backward(const Matrix<T>& in, const Matrix<T>& /*out*/,
                                  const Matrix<T>& grad_out, Matrix<T>* grad_in, bool param_grads,
                                  bool accumulate) {
  if constexpr (std::is_same_v<T, float>) {
    if (backend_ == ConvBackend::kOneDnn) {
      fast().backward(int(in.rows()), in.data(), grad_out.data(), w_, param_grads ? dw_ : nullptr,
                      db_, accumulate, grad_in ? grad_in->data() : nullptr);
      return;
    }
  }
  reference_backward(in, grad_out, grad_in, param_grads, accumulate);
}

template class ConvolutionBase<float>;
template class ConvolutionBase<double>;

}  // namespace detail

template <typename T>
Conv2d<T>::Conv2d(ImageShape input, int out_channels, int kernel, int stride,
                  Eigen::Index chunk_elements)
    : detail::ConvolutionBase<T>(false, input, conv_output(input, out_channels, kernel, stride),
                                 kernel, stride),
      chunk_elements_(chunk_elements) {}

template <typename T>
Eigen::Index Conv2d<T>::chunk_images() const {
  return std::max<Eigen::Index>(1, chunk_elements_ / (Eigen::Index(pixels()) * patch_size()));
}

// patches_ is [in * kernel^2, count * pixels]: row (c, i, j) holds, for every output pixel of
// every image of the chunk, the input value under kernel tap (i, j) of channel c. Along an output
// row these are a contiguous run of the input (stride 1) or a strided one, so lowering and its
// adjoint move whole runs, and the products below are a few large GEMMs whose output is already
// each image's (C, H, W) order.
template <typename T>
void Conv2d<T>::lower(const Matrix<T>& in, Eigen::Index first, Eigen::Index count) {
  const Eigen::Index p = pixels(), cols = chunk_images() * p;
  patches_.resize(patch_size(), cols);  // a no-op once sized
  const int plane = in_.height * in_.width;
  parallel_blocks(patch_size(), 2, [&](std::int64_t begin, std::int64_t n) {
    for (std::int64_t r = begin; r < begin + n; ++r) {
      const int c = int(r) / (kernel_ * kernel_), i = int(r) / kernel_ % kernel_,
                j = int(r) % kernel_;
      for (Eigen::Index b = 0; b < count; ++b) {
        const T* image = in.row(first + b).data() + c * plane + i * in_.width + j;
        T* dst = patches_.row(r).data() + b * p;
        for (int oh = 0; oh < out_.height; ++oh, dst += out_.width) {
          const T* src = image + oh * stride_ * in_.width;
          if (stride_ == 1)
            std::copy(src, src + out_.width, dst);
          else
            for (int ow = 0; ow < out_.width; ++ow) dst[ow] = src[ow * stride_];
        }
      }
    }
  });
}

template <typename T>
void Conv2d<T>::reference_forward(const Matrix<T>& in, Matrix<T>& out) {
  const Eigen::Index chunk = chunk_images(), p = pixels();
  pixels_.resize(out_.channels, chunk * p);
  for (Eigen::Index first = 0; first < in.rows(); first += chunk) {
    const Eigen::Index count = std::min(chunk, in.rows() - first);
    lower(in, first, count);
    // [out channels, count * pixels] = W [out, in k^2] x patches
    gemm<T>(false, false, out_.channels, int(count * p), patch_size(), T(1), w_, patch_size(),
            patches_.data(), int(patches_.cols()), T(0), pixels_.data(), int(pixels_.cols()));
    for (Eigen::Index b = 0; b < count; ++b)
      MatrixMap<T>(out.row(first + b).data(), out_.channels, p) =
          (pixels_.middleCols(b * p, p).colwise() + ConstVectorMap<T>(b_, out_.channels));
  }
}

template <typename T>
void Conv2d<T>::reference_backward(const Matrix<T>& in, const Matrix<T>& grad_out,
                                   Matrix<T>* grad_in, bool param_grads, bool accumulate) {
  const Eigen::Index chunk = chunk_images(), p = pixels();
  const int plane = in_.height * in_.width;
  pixels_.resize(out_.channels, chunk * p);
  if (grad_in) {
    grad_in->setZero();
    grad_patches_.resize(patch_size(), chunk * p);
  }
  for (Eigen::Index first = 0; first < in.rows(); first += chunk) {
    const Eigen::Index count = std::min(chunk, in.rows() - first);
    const int cols = int(count * p);
    for (Eigen::Index b = 0; b < count; ++b)  // dL/d(product), images side by side
      pixels_.middleCols(b * p, p) =
          ConstMatrixMap<T>(grad_out.row(first + b).data(), out_.channels, p);
    if (param_grads) {
      lower(in, first, count);
      const bool overwrite = first == 0 && !accumulate;
      // dW (+)= dY patches^T, db (+)= row sums of dY
      gemm<T>(false, true, out_.channels, patch_size(), cols, T(1), pixels_.data(),
              int(pixels_.cols()), patches_.data(), int(patches_.cols()), T(overwrite ? 0 : 1), dw_,
              patch_size());
      VectorMap<T> db(db_, out_.channels);
      if (overwrite) db.setZero();
      db += pixels_.leftCols(cols).rowwise().sum();
    }
    if (!grad_in) continue;
    // d patches = W^T dY, then each input value gets the sum over the taps that read it.
    gemm<T>(true, false, patch_size(), cols, out_.channels, T(1), w_, patch_size(), pixels_.data(),
            int(pixels_.cols()), T(0), grad_patches_.data(), int(grad_patches_.cols()));
    parallel_blocks(count, 2, [&](std::int64_t begin, std::int64_t n) {
      for (Eigen::Index b = begin; b < begin + n; ++b)
        for (int r = 0; r < patch_size(); ++r) {
          const int c = r / (kernel_ * kernel_), i = r / kernel_ % kernel_, j = r % kernel_;
          T* image = grad_in->row(first + b).data() + c * plane + i * in_.width + j;
          const T* src = grad_patches_.row(r).data() + b * p;
          for (int oh = 0; oh < out_.height; ++oh, src += out_.width) {
            T* dst = image + oh * stride_ * in_.width;
            for (int ow = 0; ow < out_.width; ++ow) dst[ow * stride_] += src[ow];
          }
        }
    });
  }
}

template <typename T>
ConvTranspose2d<T>::ConvTranspose2d(ImageShape input, int out_channels, int kernel, int stride,
                                    int output_padding)
    : detail::ConvolutionBase<T>(
          true, input, conv_transpose_output(input, out_channels, kernel, stride, output_padding),
          kernel, stride),
      output_padding_(output_padding) {}

// Row (c, i, j) of a taps block holds, for every input pixel (h, w), what reaches output pixel
// (h stride + i, w stride + j) of channel c through kernel tap (i, j). Images are independent, so
// each thread takes a block of them with its own taps block (its products stay on that thread).
template <typename T>
void ConvTranspose2d<T>::reference_forward(const Matrix<T>& in, Matrix<T>& out) {
  const int p = pixels(), plane = out_.height * out_.width;
  taps_.resize(Eigen::Index(num_threads()) * taps(), p);
  parallel_blocks(in.rows(), 2, [&](std::int64_t first, std::int64_t count) {
    T* block = taps_.data() + std::size_t(omp_get_thread_num()) * taps() * p;
    for (Eigen::Index b = first; b < first + count; ++b) {
      // taps = W^T x, W [in, out k^2], x [in, pixels]
      gemm<T>(true, false, taps(), p, in_.channels, T(1), w_, taps(), in.row(b).data(), p, T(0),
              block, p);
      T* image = out.row(b).data();
      for (int c = 0; c < out_.channels; ++c)
        std::fill(image + c * plane, image + (c + 1) * plane, b_[c]);
      for (int r = 0; r < taps(); ++r) {
        const int c = r / (kernel_ * kernel_), i = r / kernel_ % kernel_, j = r % kernel_;
        const T* src = block + std::size_t(r) * p;
        for (int h = 0; h < in_.height; ++h, src += in_.width) {
          T* dst = image + c * plane + (h * stride_ + i) * out_.width + j;
          for (int w = 0; w < in_.width; ++w) dst[w * stride_] += src[w];
        }
      }
    }
  });
}

template <typename T>
void ConvTranspose2d<T>::reference_backward(const Matrix<T>& in, const Matrix<T>& grad_out,
                                            Matrix<T>* grad_in, bool param_grads, bool accumulate) {
  const int p = pixels(), plane = out_.height * out_.width, threads = num_threads();
  const Eigen::Index weights = Eigen::Index(in_.channels) * taps();
  taps_.resize(Eigen::Index(threads) * taps(), p);
  // Each thread's weight and bias gradients, summed into the buffer afterwards.
  partial_grads_.resize(threads, weights + out_.channels);
  if (param_grads) partial_grads_.setZero();
  parallel_blocks(in.rows(), 2, [&](std::int64_t first, std::int64_t count) {
    const int thread = omp_get_thread_num();
    T* block = taps_.data() + std::size_t(thread) * taps() * p;
    T* dw = partial_grads_.row(thread).data();
    VectorMap<T> db(dw + weights, out_.channels);
    for (Eigen::Index b = first; b < first + count; ++b) {
      const T* image = grad_out.row(b).data();
      for (int r = 0; r < taps(); ++r) {  // the convolution's lowering of dL/d(out)
        const int c = r / (kernel_ * kernel_), i = r / kernel_ % kernel_, j = r % kernel_;
        T* dst = block + std::size_t(r) * p;
        for (int h = 0; h < in_.height; ++h, dst += in_.width) {
          const T* src = image + c * plane + (h * stride_ + i) * out_.width + j;
          for (int w = 0; w < in_.width; ++w) dst[w] = src[w * stride_];
        }
      }
      if (param_grads) {
        // dW += x d(taps)^T, db += sums of dL/d(out) per channel
        gemm<T>(false, true, in_.channels, taps(), p, T(1), in.row(b).data(), p, block, p, T(1), dw,
                taps());
        db += ConstMatrixMap<T>(image, out_.channels, plane).rowwise().sum();
      }
      if (grad_in)  // dx = W d(taps)
        gemm<T>(false, false, in_.channels, p, taps(), T(1), w_, taps(), block, p, T(0),
                grad_in->row(b).data(), p);
    }
  });
  if (!param_grads) return;
  VectorMap<T> grads(dw_, weights + out_.channels);  // db_ follows dw_ in the buffer
  if (accumulate)
    grads += partial_grads_.colwise().sum().transpose();
  else
    grads = partial_grads_.colwise().sum().transpose();
}

template class Conv2d<float>;
template class Conv2d<double>;
template class ConvTranspose2d<float>;
template class ConvTranspose2d<double>;

}  // namespace ntk_sac::nn
