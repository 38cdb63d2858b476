// Backpropagation against central finite differences, in double precision.
#include <gtest/gtest.h>

#include <random>

#include "ntk_sac/nn/blas.h"
#include "ntk_sac/nn/conv.h"
#include "ntk_sac/nn/encoder.h"
#include "ntk_sac/nn/init.h"
#include "ntk_sac/nn/mlp.h"

namespace ntk_sac::nn {
namespace {

// L(theta, x) = sum_ij W_ij * net(x)_ij with a fixed random W, so every output counts differently.
double loss(Network<double>& net, const MatrixD& x, const MatrixD& w) {
  return (net.forward(x).array() * w.array()).sum();
}

void check_gradients(Network<double>& net, int batch, double tol) {
  std::mt19937_64 rng(7);
  net.initialize(Init::kPyTorchDefault, rng);
  // Perturbed so LayerNorm's gain and bias are not at their trivial initial values.
  net.parameters() += 0.1 * VectorD::Random(Eigen::Index(net.num_parameters()));
  MatrixD x = MatrixD::Random(batch, net.in_features());
  MatrixD w = MatrixD::Random(batch, net.out_features());
  net.zero_grad();
  net.forward(x);
  net.backward(w, true, true);
  const VectorD analytic = net.gradients();
  const MatrixD analytic_input = net.input_gradient();

  const double h = 1e-6;
  auto theta = net.parameters();
  double worst = 0;
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    const double saved = theta[i];
    theta[i] = saved + h;
    const double up = loss(net, x, w);
    theta[i] = saved - h;
    const double down = loss(net, x, w);
    theta[i] = saved;
    const double numeric = (up - down) / (2 * h);
    worst = std::max(worst, std::abs(numeric - analytic[i]) / std::max(1.0, std::abs(numeric)));
  }
  EXPECT_LT(worst, tol) << net.describe();

  double worst_input = 0;
  for (Eigen::Index r = 0; r < x.rows(); ++r)
    for (Eigen::Index c = 0; c < x.cols(); ++c) {
      MatrixD xp = x, xm = x;
      xp(r, c) += h;
      xm(r, c) -= h;
      const double numeric = (loss(net, xp, w) - loss(net, xm, w)) / (2 * h);
      worst_input = std::max(
          worst_input, std::abs(numeric - analytic_input(r, c)) / std::max(1.0, std::abs(numeric)));
    }
  EXPECT_LT(worst_input, tol) << net.describe();
}

TEST(Gradients, ReluMlp) {
  auto net = make_mlp<double>({5, {7, 6}, 3, ActivationKind::kReLU});
  check_gradients(net, 4, 1e-7);
}

TEST(Gradients, TanhMlp) {
  auto net = make_mlp<double>({5, {7, 6}, 2, ActivationKind::kTanh});
  check_gradients(net, 4, 1e-7);
}

TEST(Gradients, LayerNormMlp) {
  MlpSpec spec{4, {6, 5}, 2, ActivationKind::kTanh, true};
  auto net = make_mlp<double>(spec);
  ASSERT_NE(net.describe().find("layer_norm"), std::string::npos);
  check_gradients(net, 3, 1e-6);
}

// Two convolutions (strides 2 and 1, an image that stride 2 does not tile exactly), ReLU, then a
// Linear on the flattened (C, H, W) features: a pixel encoder in miniature.
Network<double> small_encoder() {
  Network<double> net;
  // conv1's work space holds two images' patches (the batch of 3 takes two chunks), conv2's one.
  auto conv1 = std::make_unique<Conv2d<double>>(ImageShape{2, 7, 6}, 3, 3, 2, 2 * 6 * 18);
  auto conv2 = std::make_unique<Conv2d<double>>(conv1->output_shape(), 2, 2, 1, 1);
  const int features = conv2->out_features();
  net.add(std::move(conv1));
  net.add(std::make_unique<ReLU<double>>(net.out_features()));
  net.add(std::move(conv2));
  net.add(std::make_unique<Tanh<double>>(features));
  net.add(std::make_unique<Linear<double>>(features, 3));
  return net;
}

TEST(Gradients, ConvolutionalEncoder) {
  auto net = small_encoder();
  EXPECT_EQ(net.in_features(), 2 * 7 * 6);
  check_gradients(net, 3, 1e-7);
  // Without accumulate the first chunk overwrites, later chunks add: the same gradient as
  // zero_grad + accumulate, whatever was in the buffer.
  const MatrixD x = MatrixD::Random(3, net.in_features()), g = MatrixD::Random(3, 3);
  net.forward(x);
  net.zero_grad();
  net.backward(g);
  const VectorD reference = net.gradients();
  net.gradients().setConstant(7.0);
  net.backward(g, true, false, /*accumulate=*/false);
  EXPECT_TRUE(net.gradients().isApprox(reference, 1e-14));
}

TEST(PixelEncoder, HasSacAeShapesAndNames) {
  const auto net = make_pixel_encoder<float>({});
  EXPECT_EQ(net.in_features(), 9 * 84 * 84);
  EXPECT_EQ(net.out_features(), 50);
  std::vector<std::string> names;
  std::vector<std::vector<std::int64_t>> shapes;
  for (const auto& p : net.named_parameters()) {
    names.push_back(p.name);
    shapes.push_back(p.shape);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"convs.0.weight", "convs.0.bias", "convs.1.weight",
                                             "convs.1.bias", "convs.2.weight", "convs.2.bias",
                                             "convs.3.weight", "convs.3.bias", "fc.weight",
                                             "fc.bias", "ln.weight", "ln.bias"}));
  EXPECT_EQ(shapes[0], (std::vector<std::int64_t>{32, 9, 3, 3}));
  EXPECT_EQ(shapes[2], (std::vector<std::int64_t>{32, 32, 3, 3}));
  EXPECT_EQ(shapes[8],
            (std::vector<std::int64_t>{50, 32 * 35 * 35}));  // 84 -> 41 -> 39 -> 37 -> 35
}

TEST(Gradients, PixelEncoderInMiniature) {
  PixelEncoderSpec spec;
  spec.input = {3, 9, 8};
  spec.filters = 4;
  spec.strides = {2, 1};
  spec.feature_dim = 5;
  auto net = make_pixel_encoder<double>(spec);
  check_gradients(net, 2, 1e-7);
}

TEST(Conv2d, MatchesTheDefinitionInPyTorchLayout) {
  // out[o, y, x] = b[o] + sum_{c,i,j} W[o, c, i, j] in[c, s y + i, s x + j], all (C, H, W).
  const ImageShape shape{3, 8, 7};
  const int filters = 4, k = 3, s = 2;
  Network<double> net;
  net.add(std::make_unique<Conv2d<double>>(shape, filters, k, s, 1));  // one image a chunk
  std::mt19937_64 rng(5);
  net.initialize(Init::kPyTorchDefault, rng);
  const MatrixD x = MatrixD::Random(2, shape.size());
  const MatrixD y = net.forward(x);
  const int oh = (8 - k) / s + 1, ow = (7 - k) / s + 1;
  ASSERT_EQ(y.cols(), filters * oh * ow);
  const double* w = net.parameters().data();
  const double* bias = w + filters * shape.channels * k * k;
  double worst = 0;
  for (int b = 0; b < 2; ++b)
    for (int o = 0; o < filters; ++o)
      for (int r = 0; r < oh; ++r)
        for (int c = 0; c < ow; ++c) {
          double expected = bias[o];
          for (int ch = 0; ch < shape.channels; ++ch)
            for (int i = 0; i < k; ++i)
              for (int j = 0; j < k; ++j)
                expected += w[((o * shape.channels + ch) * k + i) * k + j] *
                            x(b, (ch * shape.height + s * r + i) * shape.width + s * c + j);
          worst = std::max(worst, std::abs(y(b, (o * oh + r) * ow + c) - expected));
        }
  EXPECT_LT(worst, 1e-12);
  const auto named = net.named_parameters();
  EXPECT_EQ(named[0].shape,
            (std::vector<std::int64_t>{filters, 3, k, k}));  // torch's [out, in, kh, kw]
  EXPECT_THROW(Conv2d<double>(ImageShape{3, 2, 8}, 4, 3, 1), std::invalid_argument);
}

// out[o, s y + i, s x + j] += W[c, o, i, j] in[c, y, x] (+ b[o] everywhere), all (C, H, W); the
// output padding adds rows and columns that only the bias reaches.
TEST(ConvTranspose2d, MatchesTheDefinitionInPyTorchLayout) {
  const ImageShape shape{3, 4, 5};
  const int filters = 2, k = 3, s = 2, pad = 1;
  Network<double> net;
  net.add(std::make_unique<ConvTranspose2d<double>>(shape, filters, k, s, pad));
  std::mt19937_64 rng(6);
  net.initialize(Init::kPyTorchDefault, rng);
  const MatrixD x = MatrixD::Random(2, shape.size());
  const MatrixD y = net.forward(x);
  const int oh = (4 - 1) * s + k + pad, ow = (5 - 1) * s + k + pad;
  ASSERT_EQ(y.cols(), filters * oh * ow);
  const double* w = net.parameters().data();
  const double* bias = w + shape.channels * filters * k * k;
  MatrixD expected(2, filters * oh * ow);
  for (int b = 0; b < 2; ++b) {
    for (int o = 0; o < filters; ++o)
      for (int p = 0; p < oh * ow; ++p) expected(b, o * oh * ow + p) = bias[o];
    for (int c = 0; c < shape.channels; ++c)
      for (int r = 0; r < shape.height; ++r)
        for (int q = 0; q < shape.width; ++q)
          for (int o = 0; o < filters; ++o)
            for (int i = 0; i < k; ++i)
              for (int j = 0; j < k; ++j)
                expected(b, (o * oh + s * r + i) * ow + s * q + j) +=
                    w[((c * filters + o) * k + i) * k + j] *
                    x(b, (c * shape.height + r) * shape.width + q);
  }
  EXPECT_LT((y - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(net.named_parameters()[0].shape,
            (std::vector<std::int64_t>{3, filters, k, k}));  // torch's [in, out, kh, kw]
  EXPECT_THROW(ConvTranspose2d<double>(shape, 2, 3, 2, 2), std::invalid_argument);
}

// SAC-AE's decoder in miniature: Linear, ReLU, stride-1 and stride-2 transposed convolutions.
TEST(Gradients, TransposedConvolutions) {
  Network<double> net;
  const ImageShape start{2, 3, 3};
  net.add(std::make_unique<Linear<double>>(4, start.size()));
  net.add(std::make_unique<ReLU<double>>(start.size()));
  auto up1 = std::make_unique<ConvTranspose2d<double>>(start, 3, 3, 1);
  auto up2 = std::make_unique<ConvTranspose2d<double>>(up1->output_shape(), 2, 3, 2, 1);
  const int features = up1->out_features();
  net.add(std::move(up1));
  net.add(std::make_unique<Tanh<double>>(features));
  net.add(std::move(up2));
  EXPECT_EQ(net.out_features(), 2 * 12 * 12);  // 3 -> 5 -> (5 - 1) 2 + 3 + 1
  check_gradients(net, 3, 1e-7);
  // Images split among two threads, each with its own parameter-gradient partial sums.
  const MatrixD x = MatrixD::Random(5, net.in_features()),
                g = MatrixD::Random(5, net.out_features());
  set_num_threads(1);
  net.forward(x);
  net.backward(g, true, true, false);
  const MatrixD y1 = net.output(), dx1 = net.input_gradient();
  const VectorD dw1 = net.gradients();
  set_num_threads(2);
  net.forward(x);
  net.backward(g, true, true, false);
  set_num_threads(1);
  EXPECT_TRUE(net.output().isApprox(y1, 1e-14));
  EXPECT_TRUE(net.input_gradient().isApprox(dx1, 1e-14));
  EXPECT_TRUE(net.gradients().isApprox(dw1, 1e-12));
}

TEST(Gradients, BackwardAccumulatesUntilZeroed) {
  auto net = make_mlp<double>({3, {4}, 1, ActivationKind::kReLU});
  std::mt19937_64 rng(1);
  net.initialize(Init::kOrthogonal, rng);
  MatrixD x = MatrixD::Random(2, 3), g = MatrixD::Ones(2, 1);
  net.zero_grad();
  net.forward(x);
  net.backward(g);
  const VectorD once = net.gradients();
  net.forward(x);
  net.backward(g);
  EXPECT_TRUE(net.gradients().isApprox(2 * once));
  net.zero_grad();
  EXPECT_EQ(net.gradients().squaredNorm(), 0.0);
}

// accumulate = false writes the gradients over whatever the buffer held (Linear and LayerNorm
// parameters alike): the same values as zero_grad() then an accumulating backward.
TEST(Gradients, BackwardWithoutAccumulateOverwrites) {
  MlpSpec spec{3, {5, 4}, 1, ActivationKind::kTanh};
  spec.layer_norm = true;
  auto net = make_mlp<double>(spec);
  std::mt19937_64 rng(2);
  net.initialize(Init::kOrthogonal, rng);
  MatrixD x(4, 3);
  std::normal_distribution<double> normal;
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  const MatrixD g = MatrixD::Constant(4, 1, 0.7);
  net.zero_grad();
  net.forward(x);
  net.backward(g);
  const VectorD reference = net.gradients();
  net.gradients().setConstant(123.0);  // stale values a forgotten zero_grad() would keep
  net.forward(x);
  net.backward(g, true, false, /*accumulate=*/false);
  EXPECT_TRUE(net.gradients().isApprox(reference, 1e-14));
  EXPECT_GT(reference.cwiseAbs().minCoeff(), 0.0);  // every parameter got a gradient
}

TEST(Gradients, PerSampleWeightsAreRowsOfTheOutputGradient) {
  // backward with weights w equals the sum over samples of w_i * grad Q(x_i).
  auto net = make_mlp<double>({3, {5, 4}, 1, ActivationKind::kTanh});
  std::mt19937_64 rng(2);
  net.initialize(Init::kPyTorchDefault, rng);
  MatrixD x = MatrixD::Random(3, 3);
  MatrixD w(3, 1);
  w << 0.5, -2.0, 3.0;
  net.zero_grad();
  net.forward(x);
  net.backward(w);
  const VectorD batched = net.gradients();
  VectorD summed = VectorD::Zero(batched.size());
  for (int i = 0; i < 3; ++i) {
    net.zero_grad();
    net.forward(x.row(i));
    net.backward(MatrixD::Ones(1, 1));
    summed += w(i, 0) * net.gradients();
  }
  EXPECT_TRUE(batched.isApprox(summed, 1e-12));
}

// y = 2 x, a layer without backward_rows: input_gradient_of_rows must fall back to the batch.
class Twice : public Layer<double> {
 public:
  explicit Twice(int n) : n_(n) {}
  std::string type() const override { return "test_twice"; }
  int in_features() const override { return n_; }
  int out_features() const override { return n_; }
  void forward(const MatrixD& in, MatrixD& out) override { out = 2 * in; }
  void backward(const MatrixD&, const MatrixD&, const MatrixD& grad_out, MatrixD* grad_in, bool,
                bool) override {
    if (grad_in) *grad_in = 2 * grad_out;
  }
  std::unique_ptr<Layer<double>> clone() const override { return std::make_unique<Twice>(n_); }

 private:
  int n_;
};

class RowGradients : public ::testing::TestWithParam<std::string> {};

TEST_P(RowGradients, MatchWholeBatchBackwardOfEachRow) {
  const std::string kind = GetParam();
  auto net = make_mlp<double>({5,
                               {7, 6},
                               2,
                               kind == "tanh" ? ActivationKind::kTanh : ActivationKind::kReLU,
                               kind == "layer_norm"});
  if (kind == "fallback") net.add(std::make_unique<Twice>(2));
  std::mt19937_64 rng(3);
  net.initialize(Init::kPyTorchDefault, rng);
  net.parameters() += 0.1 * VectorD::Random(Eigen::Index(net.num_parameters()));
  const MatrixD x = MatrixD::Random(8, 5);
  const RowIndices rows = {6, 1, 4, 0};                           // unordered, not every row
  MatrixD g = MatrixD::Random(Eigen::Index(rows.size()) + 2, 2);  // extra rows are ignored
  net.forward(x);
  net.zero_grad();
  const MatrixD by_rows = net.input_gradient_of_rows(rows, g);
  ASSERT_EQ(by_rows.rows(), Eigen::Index(rows.size()));
  EXPECT_EQ(net.gradients().cwiseAbs().maxCoeff(), 0.0);  // no parameter gradients
  for (std::size_t k = 0; k < rows.size(); ++k) {  // the reference: the batch with one row set
    MatrixD one = MatrixD::Zero(8, 2);
    one.row(rows[k]) = g.row(Eigen::Index(k));
    net.backward(one, false, true);
    EXPECT_TRUE(by_rows.row(Eigen::Index(k)).isApprox(net.input_gradient().row(rows[k]), 1e-12))
        << kind << " row " << rows[k];
  }
  EXPECT_THROW(net.input_gradient_of_rows({8}, g), std::out_of_range);
  EXPECT_THROW(net.input_gradient_of_rows({1, 3, 1}, g), std::invalid_argument);
  EXPECT_THROW(net.input_gradient_of_rows(rows, MatrixD::Zero(2, 2)), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Layers, RowGradients,
                         ::testing::Values("relu", "tanh", "layer_norm", "fallback"));

TEST(Network, ParametersAreOneContiguousBufferInTorchOrder) {
  auto net = make_mlp<float>({30, {256, 256}, 1, ActivationKind::kReLU});
  const auto named = net.named_parameters("Q1.");
  ASSERT_EQ(named.size(), 6u);
  EXPECT_EQ(named[0].name, "Q1.0.weight");
  EXPECT_EQ(named[0].shape, (std::vector<std::int64_t>{256, 30}));
  EXPECT_EQ(named[1].name, "Q1.0.bias");
  EXPECT_EQ(named[2].name, "Q1.2.weight");
  EXPECT_EQ(named[4].name, "Q1.4.weight");
  EXPECT_EQ(named[5].shape, (std::vector<std::int64_t>{1}));
  std::size_t expected_offset = 0;
  for (const auto& p : named) {
    EXPECT_EQ(p.offset, expected_offset);
    expected_offset += p.size;
  }
  EXPECT_EQ(expected_offset, net.num_parameters());
  EXPECT_EQ(net.num_parameters(), std::size_t(30 * 256 + 256 + 256 * 256 + 256 + 256 + 1));
}

TEST(Network, ParameterGroupSharesOneBufferAndKeepsValues) {
  auto q1 = make_mlp<float>({4, {8}, 1, ActivationKind::kReLU});
  auto q2 = make_mlp<float>({4, {8}, 1, ActivationKind::kReLU});
  std::mt19937_64 rng(5);
  q1.initialize(Init::kOrthogonal, rng);
  q2.initialize(Init::kOrthogonal, rng);
  const VectorF p1 = q1.parameters(), p2 = q2.parameters();
  MatrixF x = MatrixF::Random(3, 4);
  const MatrixF y1 = q1.forward(x);
  ParameterGroup<float> group({&q1, &q2});
  ASSERT_EQ(group.size(), q1.num_parameters() + q2.num_parameters());
  EXPECT_EQ(group.parameters().head(p1.size()), p1);
  EXPECT_EQ(group.parameters().tail(p2.size()), p2);
  EXPECT_EQ(q1.forward(x), y1);
  group.parameters().setZero();  // one vector operation reaches both networks
  EXPECT_EQ(q2.parameters().squaredNorm(), 0.f);
  q1.forward(x);
  q1.backward(MatrixF::Ones(3, 1));
  EXPECT_GT(group.gradients().head(p1.size()).squaredNorm(), 0.f);
  EXPECT_EQ(group.gradients().tail(p2.size()).squaredNorm(), 0.f);
}

TEST(Network, RejectsWrongInputWidth) {
  auto net = make_mlp<float>({4, {8}, 1, ActivationKind::kReLU});
  MatrixF x = MatrixF::Zero(2, 5);
  EXPECT_THROW(net.forward(x), std::invalid_argument);
}

TEST(Init, OrthogonalHasOrthonormalRowsOrColumns) {
  std::mt19937_64 rng(11);
  MatrixF tall(12, 5), wide(5, 12);
  orthogonal_(MatrixMap<float>(tall.data(), 12, 5), rng);
  orthogonal_(MatrixMap<float>(wide.data(), 5, 12), rng);
  EXPECT_TRUE((tall.transpose() * tall).isApprox(MatrixF::Identity(5, 5), 1e-5f));
  EXPECT_TRUE((wide * wide.transpose()).isApprox(MatrixF::Identity(5, 5), 1e-5f));
}

TEST(Init, PyTorchDefaultLinearBounds) {
  auto net = make_mlp<double>({16, {64}, 4, ActivationKind::kReLU});
  std::mt19937_64 rng(13);
  net.initialize(Init::kPyTorchDefault, rng);
  for (const auto& p : net.named_parameters()) {
    const double fan_in = p.name.rfind("0.", 0) == 0 ? 16 : 64;
    const auto values = net.parameters().segment(Eigen::Index(p.offset), Eigen::Index(p.size));
    EXPECT_LE(values.cwiseAbs().maxCoeff(), 1 / std::sqrt(fan_in)) << p.name;
    EXPECT_GT(values.cwiseAbs().maxCoeff(), 0.8 / std::sqrt(fan_in)) << p.name;
  }
}

TEST(Mlp, ParsesWidthsAndActivations) {
  EXPECT_EQ(parse_widths("1024,1024"), (std::vector<int>{1024, 1024}));
  EXPECT_THROW(parse_widths("256,,256"), std::invalid_argument);
  EXPECT_THROW(parse_widths("256,x"), std::invalid_argument);
  EXPECT_THROW(parse_widths("-3"), std::invalid_argument);
  EXPECT_EQ(parse_activation("tanh"), ActivationKind::kTanh);
  EXPECT_THROW(parse_activation("gelu"), std::invalid_argument);
}

}  // namespace
}  // namespace ntk_sac::nn
