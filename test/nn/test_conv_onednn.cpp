// The oneDNN convolutions (float's default) against the patches-and-GEMM reference: same
// parameters, same batch, the same outputs and gradients, with and without blocked images
// between layers.
#include <gtest/gtest.h>

#include <random>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/network.h"

namespace ntk_sac::nn {
namespace {

using Blocked = ActivationLayout;

// Encoder-like: stride-2 conv of a 9-channel image, ReLU, two stride-1 convs (32 and 16 filters).
Network<float> encoder(ConvBackend backend, bool blocked) {
  Network<float> net;
  auto c1 = std::make_unique<Conv2d<float>>(ImageShape{9, 17, 16}, 32, 3, 2);
  auto c2 = std::make_unique<Conv2d<float>>(c1->output_shape(), 32, 3, 1);
  auto c3 = std::make_unique<Conv2d<float>>(c2->output_shape(), 16, 3, 1);
  for (auto* c : {c1.get(), c2.get(), c3.get()}) c->set_backend(backend);
  if (blocked) {
    c1->set_layouts(Blocked::kPyTorch, Blocked::kBlocked);
    c2->set_layouts(Blocked::kBlocked, Blocked::kBlocked);
    c3->set_layouts(Blocked::kBlocked, Blocked::kPyTorch);
  }
  const int f1 = c1->out_features(), f2 = c2->out_features();
  net.add(std::move(c1));
  net.add(std::make_unique<ReLU<float>>(f1));
  net.add(std::move(c2));
  net.add(std::make_unique<ReLU<float>>(f2));
  net.add(std::move(c3));
  return net;
}

// Decoder-like: stride-1 transposed conv (32 -> 32), ReLU, stride-2 one to 9 channels with
// output padding 1 (SAC-AE's last deconvolution).
Network<float> decoder(ConvBackend backend, bool blocked) {
  Network<float> net;
  auto d1 = std::make_unique<ConvTranspose2d<float>>(ImageShape{32, 6, 5}, 32, 3, 1);
  auto d2 = std::make_unique<ConvTranspose2d<float>>(d1->output_shape(), 9, 3, 2, 1);
  for (auto* d : {d1.get(), d2.get()}) d->set_backend(backend);
  if (blocked) {
    d1->set_layouts(Blocked::kPyTorch, Blocked::kBlocked);
    d2->set_layouts(Blocked::kBlocked, Blocked::kPyTorch);
  }
  const int f1 = d1->out_features();
  net.add(std::move(d1));
  net.add(std::make_unique<ReLU<float>>(f1));
  net.add(std::move(d2));
  return net;
}

float max_error(const MatrixF& a, const MatrixF& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1e-6f, b.cwiseAbs().maxCoeff());
}

void expect_same_as_reference(Network<float> (*make)(ConvBackend, bool), bool blocked,
                              int threads) {
  set_num_threads(threads);
  Network<float> fast = make(ConvBackend::kOneDnn, blocked), ref = make(ConvBackend::kGemm, false);
  std::mt19937_64 rng(3);
  ref.initialize(Init::kPyTorchDefault, rng);
  fast.parameters() = ref.parameters();
  const MatrixF x = MatrixF::Random(5, ref.in_features());
  const MatrixF g = MatrixF::Random(5, ref.out_features());
  for (auto* net : {&fast, &ref}) {
    net->forward(x);
    net->backward(g, true, true, false);
  }
  EXPECT_LT(max_error(fast.output(), ref.output()), 1e-5);
  EXPECT_LT(max_error(fast.input_gradient(), ref.input_gradient()), 1e-5);
  EXPECT_LT(max_error(fast.gradients(), ref.gradients()), 1e-5);
  // Accumulating adds a second batch's gradients to the first's.
  const VectorF first = ref.gradients();
  const MatrixF x2 = MatrixF::Random(5, ref.in_features());
  for (auto* net : {&fast, &ref}) {
    net->forward(x2);
    net->backward(g, true, false, true);
  }
  EXPECT_LT(max_error(fast.gradients(), ref.gradients()), 1e-5);
  EXPECT_GT((ref.gradients() - first).norm(), 0.1f * first.norm());
  // Another batch size re-plans the primitives.
  const MatrixF x3 = x.topRows(2);
  EXPECT_LT(max_error(fast.forward(x3), ref.forward(x3)), 1e-5);
  set_num_threads(1);
}

TEST(OneDnnConv, ConvolutionsMatchTheReferenceStride1And2) {
  expect_same_as_reference(encoder, false, 1);
}

TEST(OneDnnConv, BlockedImagesBetweenConvolutionsMatchTheReference) {
  expect_same_as_reference(encoder, true, 1);
  expect_same_as_reference(encoder, true, 2);
}

TEST(OneDnnConv, TransposedConvolutionsMatchTheReference) {
  expect_same_as_reference(decoder, false, 1);
  expect_same_as_reference(decoder, true, 2);
}

TEST(OneDnnConv, IsFloatsDefaultAndUsesOneDnnKernels) {
  Conv2d<float> conv(ImageShape{32, 12, 12}, 32, 3, 1);
  EXPECT_EQ(conv.backend(), ConvBackend::kOneDnn);
  EXPECT_EQ(Conv2d<double>(ImageShape{3, 5, 5}, 2, 3, 1).backend(), ConvBackend::kGemm);
  EXPECT_NE(conv.implementations(4).find("jit"), std::string::npos) << conv.implementations(4);
}

TEST(OneDnnConv, RejectsLayoutsAndBackendsThatDoNotFit) {
  Conv2d<float> conv(ImageShape{9, 12, 12}, 32, 3, 2);
  try {
    conv.set_layouts(Blocked::kBlocked, Blocked::kPyTorch);
    FAIL() << "a blocked 9-channel input was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("multiple of 16 channels, not 9"), std::string::npos)
        << e.what();
  }
  conv.set_layouts(Blocked::kPyTorch, Blocked::kBlocked);
  EXPECT_THROW(conv.set_backend(ConvBackend::kGemm), std::invalid_argument);
  Conv2d<double> d(ImageShape{3, 5, 5}, 2, 3, 1);
  EXPECT_THROW(d.set_backend(ConvBackend::kOneDnn), std::invalid_argument);
  EXPECT_THROW(ConvTranspose2d<float>(ImageShape{32, 4, 4}, 9, 3, 2, 1)
                   .set_layouts(Blocked::kPyTorch, Blocked::kBlocked),
               std::invalid_argument);
}

}  // namespace
}  // namespace ntk_sac::nn
