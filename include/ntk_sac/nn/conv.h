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

/// torch.nn.Conv2d(in, out, kernel, stride) without padding: weight [out, in, kernel, kernel],
/// bias [out]. Float runs oneDNN's primitives (see ConvBackend). The reference (kGemm) lowers
/// images, a chunk of them at a time, to a matrix of patches (one row per output pixel), so each
/// chunk is one large GEMM; the patches are rebuilt in backward from the input instead of being
/// kept, so memory stays at one chunk's (~8 MB) whatever the batch.
template <typename T>
class Conv2d : public Layer<T> {
 public:
  /// `chunk_elements`: the patch matrix of a chunk of images holds at most this many elements
  /// (or one image's).
  Conv2d(ImageShape input, int out_channels, int kernel, int stride,
         Eigen::Index chunk_elements = Eigen::Index(1) << 21);
  ~Conv2d() override;
  std::string type() const override { return "conv2d"; }
  int in_features() const override { return in_.size(); }
  int out_features() const override { return out_.size(); }
  std::vector<ParameterShape> parameter_shapes() const override {
    return {{"weight", {out_.channels, in_.channels, kernel_, kernel_}}, {"bias", {out_.channels}}};
  }
  void bind(T* params, T* grads) override;
  /// kPyTorchDefault: U(+-1/sqrt(in * kernel^2)) for weight and bias, as torch.nn.Conv2d.
  /// kOrthogonal: an orthogonal [out, in * kernel^2] weight, zero bias.
  void initialize(Init scheme, std::mt19937_64& rng) override;
  void forward(const Matrix<T>& in, Matrix<T>& out) override;
  void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                Matrix<T>* grad_in, bool param_grads, bool accumulate) override;
  std::unique_ptr<Layer<T>> clone() const override {
    auto copy = std::make_unique<Conv2d>(in_, out_.channels, kernel_, stride_, chunk_elements_);
    copy->set_backend(backend_);
    copy->set_layouts(in_layout_, out_layout_);
    return copy;
  }

  ImageShape input_shape() const { return in_; }
  ImageShape output_shape() const { return out_; }
  /// kGemm or kOneDnn (float only); throws std::invalid_argument naming what does not fit.
  void set_backend(ConvBackend backend);
  /// Blocked sides need the oneDNN backend and a multiple of 16 channels.
  void set_layouts(ActivationLayout input, ActivationLayout output);
  ConvBackend backend() const { return backend_; }
  /// The oneDNN implementations (forward, backward data, backward weights) at `rows` images.
  std::string implementations(int rows);

 private:
  int patch_size() const { return in_.channels * kernel_ * kernel_; }
  int pixels() const { return out_.height * out_.width; }
  Eigen::Index chunk_images() const;
  /// Patches of images [first, first + count) of `in` into the first columns of patches_.
  void lower(const Matrix<T>& in, Eigen::Index first, Eigen::Index count);
  ImageShape in_, out_;
  int kernel_, stride_;
  Eigen::Index chunk_elements_;
  T *w_ = nullptr, *b_ = nullptr, *dw_ = nullptr, *db_ = nullptr;
  // One chunk's work space, a column per output pixel of each image (image, row, column):
  Matrix<T> patches_;  // [in * kernel^2, ...], rows in the weight's (channel, row, column) order
  Matrix<T> pixels_;   // [out channels, ...]: the product, or its gradient
  Matrix<T> grad_patches_;  // [in * kernel^2, ...]
  ConvBackend backend_;
  ActivationLayout in_layout_ = ActivationLayout::kPyTorch,
                   out_layout_ = ActivationLayout::kPyTorch;
  std::unique_ptr<detail::OneDnnConvolution> fast_;  // created at the first pass
  detail::OneDnnConvolution& fast();
};

/// torch.nn.ConvTranspose2d(in, out, kernel, stride, output_padding=op) without padding: weight
/// [in, out, kernel, kernel], bias [out]; output (H - 1) stride + kernel + op per side. The adjoint
/// of a convolution, which is SAC-AE's pixel decoder's upsampling. Float runs oneDNN's
/// deconvolution; the reference (kGemm) spreads each image's input pixels through the kernel (one
/// GEMM per image, then the taps are added into place; images split among the threads).
template <typename T>
class ConvTranspose2d : public Layer<T> {
 public:
  ConvTranspose2d(ImageShape input, int out_channels, int kernel, int stride,
                  int output_padding = 0);
  ~ConvTranspose2d() override;
  std::string type() const override { return "conv_transpose2d"; }
  int in_features() const override { return in_.size(); }
  int out_features() const override { return out_.size(); }
  std::vector<ParameterShape> parameter_shapes() const override {
    return {{"weight", {in_.channels, out_.channels, kernel_, kernel_}}, {"bias", {out_.channels}}};
  }
  void bind(T* params, T* grads) override;
  /// kPyTorchDefault: U(+-1/sqrt(out * kernel^2)) as torch.nn.ConvTranspose2d (its fan_in is
  /// weight.size(1) * kernel^2). kOrthogonal: an orthogonal [in, out * kernel^2] weight, zero bias.
  void initialize(Init scheme, std::mt19937_64& rng) override;
  void forward(const Matrix<T>& in, Matrix<T>& out) override;
  void backward(const Matrix<T>& in, const Matrix<T>& out, const Matrix<T>& grad_out,
                Matrix<T>* grad_in, bool param_grads, bool accumulate) override;
  std::unique_ptr<Layer<T>> clone() const override {
    auto copy =
        std::make_unique<ConvTranspose2d>(in_, out_.channels, kernel_, stride_, output_padding_);
    copy->set_backend(backend_);
    copy->set_layouts(in_layout_, out_layout_);
    return copy;
  }

  ImageShape input_shape() const { return in_; }
  ImageShape output_shape() const { return out_; }
  /// kGemm or kOneDnn (float only); throws std::invalid_argument naming what does not fit.
  void set_backend(ConvBackend backend);
  /// Blocked sides need the oneDNN backend and a multiple of 16 channels.
  void set_layouts(ActivationLayout input, ActivationLayout output);
  ConvBackend backend() const { return backend_; }
  /// The oneDNN implementations (forward, backward data, backward weights) at `rows` images.
  std::string implementations(int rows);

 private:
  int taps() const { return out_.channels * kernel_ * kernel_; }
  int pixels() const { return in_.height * in_.width; }
  ImageShape in_, out_;
  int kernel_, stride_, output_padding_;
  T *w_ = nullptr, *b_ = nullptr, *dw_ = nullptr, *db_ = nullptr;
  Matrix<T> taps_;           // [threads * out * kernel^2, input pixels]: each thread's image's taps
  Matrix<T> partial_grads_;  // [threads, weights + bias]: each thread's parameter gradients
  ConvBackend backend_;
  ActivationLayout in_layout_ = ActivationLayout::kPyTorch,
                   out_layout_ = ActivationLayout::kPyTorch;
  std::unique_ptr<detail::OneDnnConvolution> fast_;  // created at the first pass
  detail::OneDnnConvolution& fast();
};

}  // namespace ntk_sac::nn
