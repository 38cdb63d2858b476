// 2-D convolution for pixel encoders. An image is one batch row in PyTorch's (C, H, W) order, so
// a convolution is a Layer like any other and its output feeds a Linear layer directly, with the
// same flattening as torch.flatten(start_dim=1).
#pragma once

#include <memory>

#include "ntk_sac/nn/layer.h"

namespace ntk_sac::nn {
namespace detail {
class OneDnnConvolution;
}

/// Shape of one image: channels x height x width.
struct ImageShape {
  int channels = 0, height = 0, width = 0;
  int size() const { return channels * height * width; }
  bool operator==(const ImageShape& o) const {
    return channels == o.channels && height == o.height && width == o.width;
  }
};

/// How the fast path computes: oneDNN's convolution primitives (float only, the default for
/// float), or patches and GEMMs (the reference, and double's).
enum class ConvBackend { kGemm, kOneDnn };

/// How the images of a batch row are ordered: PyTorch's (C, H, W), or oneDNN's channel blocks of
/// 16 (nChw16c), which the fast path keeps between two convolutions so that no reorder runs
/// there. Only elementwise layers (ReLU) may sit between two layers that share a blocked image.
enum class ActivationLayout { kPyTorch, kBlocked };

namespace detail {

/// What Conv2d and ConvTranspose2d share: the geometry, a weight [rows, ...] then a bias [out]
/// in the parameter buffer, the backend and layouts, and the oneDNN primitives that float runs.
/// The reference (kGemm) passes are each class's own.
template <typename T>
class ConvolutionBase : public Layer<T> {
 public:
  ~ConvolutionBase() override;
  int in_features() const override { return in_.size(); }
  int out_features() const override { return out_.size(); }
  std::vector<ParameterShape> parameter_shapes() const override {
    return {{"weight", {weight_rows(), weight_columns() / (kernel_ * kernel_), kernel_, kernel_}},
            {"bias", {out_.channels}}};
  }
  void bind(T* params, T* grads) override;
  /// kPyTorchDefault: U(+-1/sqrt(fan_in)) for weight and bias, fan_in being the weight's size
  /// over its first dimension, as PyTorch computes it. kOrthogonal: an orthogonal
  /// [rows, fan_in] weight, zero bias.
  void initialize(Init scheme, std::mt19937_64& rng) override;
  void forward(const Matrix<T>& in, Matrix<T>& out) override;
  void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                Matrix<T>* grad_in, bool param_grads, bool accumulate) override;

  ImageShape input_shape() const { return in_; }
  ImageShape output_shape() const { return out_; }
  /// kGemm or kOneDnn (float only); throws std::invalid_argument naming what does not fit.
  void set_backend(ConvBackend backend);
  /// Blocked sides need the oneDNN backend and a multiple of 16 channels.
  void set_layouts(ActivationLayout input, ActivationLayout output);
  ConvBackend backend() const { return backend_; }
  /// The oneDNN implementations (forward, backward data, backward weights) at `rows` images.
  std::string implementations(int rows);

 protected:
  /// `transposed`: the weight is [in, out, k, k] (ConvTranspose2d), else [out, in, k, k].
  ConvolutionBase(bool transposed, ImageShape in, ImageShape out, int kernel, int stride);
  /// The copy of this layer `copy`, with this one's backend and layouts.
  std::unique_ptr<Layer<T>> with_settings(std::unique_ptr<ConvolutionBase> copy) const;
  int weight_rows() const { return transposed_ ? in_.channels : out_.channels; }
  int weight_columns() const {
    return (transposed_ ? out_.channels : in_.channels) * kernel_ * kernel_;
  }

  ImageShape in_, out_;
  int kernel_, stride_;
  T *w_ = nullptr, *b_ = nullptr, *dw_ = nullptr, *db_ = nullptr;

 private:
  virtual void reference_forward(const Matrix<T>& in, Matrix<T>& out) = 0;
  virtual void reference_backward(const Matrix<T>& in, const Matrix<T>& grad_out,
                                  Matrix<T>* grad_in, bool param_grads, bool accumulate) = 0;
  const char* name() const { return transposed_ ? "ConvTranspose2d" : "Conv2d"; }
  OneDnnConvolution& fast();

  bool transposed_;
  ConvBackend backend_;
  ActivationLayout in_layout_ = ActivationLayout::kPyTorch,
                   out_layout_ = ActivationLayout::kPyTorch;
  std::unique_ptr<OneDnnConvolution> fast_;  // created at the first pass
};

}  // namespace detail

/// torch.nn.Conv2d(in, out, kernel, stride) without padding: weight [out, in, kernel, kernel],
/// bias [out]; initialized as torch.nn.Conv2d (fan_in in * kernel^2). Float runs oneDNN's
/// primitives (see ConvBackend). The reference (kGemm) lowers images, a chunk of them at a time,
/// to a matrix of patches (one row per output pixel), so each chunk is one large GEMM; the
/// patches are rebuilt in backward from the input instead of being kept, so memory stays at one
/// chunk's (~8 MB) whatever the batch.
template <typename T>
class Conv2d : public detail::ConvolutionBase<T> {
 public:
  /// `chunk_elements`: the patch matrix of a chunk of images holds at most this many elements
  /// (or one image's).
  Conv2d(ImageShape input, int out_channels, int kernel, int stride,
         Eigen::Index chunk_elements = Eigen::Index(1) << 21);
  std::string type() const override { return "conv2d"; }
  std::unique_ptr<Layer<T>> clone() const override {
    return this->with_settings(
        std::make_unique<Conv2d>(in_, out_.channels, kernel_, stride_, chunk_elements_));
  }

 private:
  using Base = detail::ConvolutionBase<T>;
  using Base::b_, Base::db_, Base::dw_, Base::in_, Base::kernel_, Base::out_, Base::stride_,
      Base::w_;
  void reference_forward(const Matrix<T>& in, Matrix<T>& out) override;
  void reference_backward(const Matrix<T>& in, const Matrix<T>& grad_out, Matrix<T>* grad_in,
                          bool param_grads, bool accumulate) override;
  int patch_size() const { return this->weight_columns(); }
  int pixels() const { return out_.height * out_.width; }
  Eigen::Index chunk_images() const;
  /// Patches of images [first, first + count) of `in` into the first columns of patches_.
  void lower(const Matrix<T>& in, Eigen::Index first, Eigen::Index count);
  Eigen::Index chunk_elements_;
  // One chunk's work space, a column per output pixel of each image (image, row, column):
  Matrix<T> patches_;  // [in * kernel^2, ...], rows in the weight's (channel, row, column) order
  Matrix<T> pixels_;   // [out channels, ...]: the product, or its gradient
  Matrix<T> grad_patches_;  // [in * kernel^2, ...]
};

/// torch.nn.ConvTranspose2d(in, out, kernel, stride, output_padding=op) without padding: weight
/// [in, out, kernel, kernel], bias [out]; output (H - 1) stride + kernel + op per side;
/// initialized as torch.nn.ConvTranspose2d (fan_in out * kernel^2, from weight.size(1)). The
/// adjoint of a convolution, which is SAC-AE's pixel decoder's upsampling. Float runs oneDNN's
/// deconvolution; the reference (kGemm) spreads each image's input pixels through the kernel (one
/// GEMM per image, then the taps are added into place; images split among the threads).
template <typename T>
class ConvTranspose2d : public detail::ConvolutionBase<T> {
 public:
  ConvTranspose2d(ImageShape input, int out_channels, int kernel, int stride,
                  int output_padding = 0);
  std::string type() const override { return "conv_transpose2d"; }
  std::unique_ptr<Layer<T>> clone() const override {
    return this->with_settings(
        std::make_unique<ConvTranspose2d>(in_, out_.channels, kernel_, stride_, output_padding_));
  }

 private:
  using Base = detail::ConvolutionBase<T>;
  using Base::b_, Base::db_, Base::dw_, Base::in_, Base::kernel_, Base::out_, Base::stride_,
      Base::w_;
  void reference_forward(const Matrix<T>& in, Matrix<T>& out) override;
  void reference_backward(const Matrix<T>& in, const Matrix<T>& grad_out, Matrix<T>* grad_in,
                          bool param_grads, bool accumulate) override;
  int taps() const { return this->weight_columns(); }
  int pixels() const { return in_.height * in_.width; }
  int output_padding_;
  Matrix<T> taps_;           // [threads * out * kernel^2, input pixels]: each thread's image's taps
  Matrix<T> partial_grads_;  // [threads, weights + bias]: each thread's parameter gradients
};

}  // namespace ntk_sac::nn
