// Network::infer: the output of forward, bit for bit, without the activations backward needs
// (ReLU and Tanh in place, no input copy), and backward refused until the next forward.
#include <gtest/gtest.h>

#include <random>

#include "common/errors.h"
#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/nn/network.h"
#include "ntk_sac/support/allocation_counter.h"

namespace ntk_sac::nn {
namespace {

// A pixel encoder's stack ending in a ReLU, in oneDNN's blocked layout between the convolutions,
// then a Tanh MLP head: an elementwise layer last, after a layer with parameters, and in between.
Network<float> conv_stack() {
  Network<float> net;
  auto c1 = std::make_unique<Conv2d<float>>(ImageShape{9, 17, 16}, 32, 3, 2);
  auto c2 = std::make_unique<Conv2d<float>>(c1->output_shape(), 32, 3, 1);
  c1->set_layouts(ActivationLayout::kPyTorch, ActivationLayout::kBlocked);
  c2->set_layouts(ActivationLayout::kBlocked, ActivationLayout::kPyTorch);
  const int f1 = c1->out_features(), f2 = c2->out_features();
  net.add(std::move(c1));
  net.add(std::make_unique<ReLU<float>>(f1));
  net.add(std::move(c2));
  net.add(std::make_unique<ReLU<float>>(f2));
  return net;
}

template <typename T>
void expect_infer_is_forward(Network<T>& net, int batch) {
  std::mt19937_64 rng(5);
  net.initialize(Init::kPyTorchDefault, rng);
  const Matrix<T> x = Matrix<T>::Random(batch, net.in_features());
  const Matrix<T> expected = net.forward(x);
  const Matrix<T> x_before = x;
  const Matrix<T>& inferred = net.infer(x);
  EXPECT_EQ(inferred, expected) << net.describe();
  EXPECT_EQ(&inferred, &net.output());
  EXPECT_EQ(x, x_before);  // the input is read, never written over
  // Again: the buffers are reused. It allocates no more than forward does (nothing for an MLP;
  // oneDNN's execute allocates inside for a convolution).
  const auto forward_allocations = support::allocations_during([&] { net.forward(x); });
  EXPECT_LE(support::allocations_during([&] { net.infer(x); }), forward_allocations);
  EXPECT_EQ(net.output(), expected);
}

TEST(Infer, MatchesForwardForMlps) {
  auto relu = make_mlp<double>({5, {7, 6}, 3, ActivationKind::kReLU});
  expect_infer_is_forward(relu, 4);
  const MatrixD zeros = MatrixD::Zero(4, 5);
  EXPECT_EQ(support::allocations_during([&] { relu.infer(zeros); }), 0u);
  MlpSpec layer_norm{4, {6, 5}, 2, ActivationKind::kTanh, true};
  auto tanh = make_mlp<float>(layer_norm);
  expect_infer_is_forward(tanh, 3);
}

TEST(Infer, MatchesForwardForConvolutionsEndingInReLU) {
  auto net = conv_stack();
  expect_infer_is_forward(net, 3);
}

TEST(Infer, BackwardIsRefusedUntilTheNextForward) {
  auto net = make_mlp<double>({3, {4}, 2, ActivationKind::kReLU});
  std::mt19937_64 rng(1);
  net.initialize(Init::kPyTorchDefault, rng);
  const MatrixD x = MatrixD::Random(2, 3), g = MatrixD::Random(2, 2);
  net.forward(x);
  net.infer(x);
  EXPECT_CONTAINS(test::error_of<std::logic_error>([&] { net.backward(g); }),
                  "the last pass was infer()");
  EXPECT_CONTAINS(test::error_of<std::logic_error>([&] { net.input_gradient_of_rows({0}, g); }),
                  "the last pass was infer()");
  EXPECT_CONTAINS(test::error_of<std::invalid_argument>([&] { net.infer(MatrixD::Zero(2, 4)); }),
                  "Network::infer: input has 4 features, network takes 3");
  EXPECT_CONTAINS(test::error_of<std::invalid_argument>([&] { net.forward(MatrixD::Zero(2, 4)); }),
                  "Network::forward: input has 4 features, network takes 3");
  // A forward makes backward possible again, with the gradients of a network never inferred.
  auto fresh = net;
  net.forward(x);
  net.backward(g, true, false, false);
  fresh.forward(x);
  fresh.backward(g, true, false, false);
  EXPECT_EQ(net.gradients(), fresh.gradients());
}

}  // namespace
}  // namespace ntk_sac::nn
